export { createViewer, type FrameInfo, type MotionData, type Viewer } from './viewer';
export { type MotionSpec } from './motionSpec';
export { type PlaybackState } from './playback';
