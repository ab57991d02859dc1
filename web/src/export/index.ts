export { exportGLB, type GlbSource } from './glb';
export { exportBVH, type BvhOptions } from './bvh';
export { exportJointsJSON, parseJointsJSON, type JointsDocument, type JointsMetadata } from './jointsJson';
