/**
 * The fixed part of the scene: renderer, camera, orbit controls, lights and a ground
 * that receives shadows. Knows nothing of motions; the viewer moves the camera target
 * and the shadow box through cameraRig.ts.
 */
import {
  ACESFilmicToneMapping, Color, DataTexture, DirectionalLight, Fog, HemisphereLight, LinearMipmapLinearFilter, Mesh,
  MeshStandardMaterial, PCFShadowMap, PerspectiveCamera, PlaneGeometry, RepeatWrapping, Scene, SRGBColorSpace,
  WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

/** Floor size in metres; generated motions (<= 9.8 s) stay well inside it. */
const GROUND_SIZE_M = 60;
/** Floor texture: one texel tile per metre, with a line along two edges. */
const GRID_TILE_TEXELS = 64;
const GRID_LINE_TEXELS = 2;
const GRID_FLOOR_SHADE = 225;
const GRID_LINE_SHADE = 170;
const BACKGROUND = 0xeef0f3;
/** Never render more pixels than 2x CSS: sharper buys little and costs the GPU. */
const MAX_PIXEL_RATIO = 2;
/** Sun direction (from the target towards the light), scaled by the shadow radius. */
const SUN_DIRECTION = [0.45, 1, 0.6] as const;
/**
 * Shadow map texels per side. The box spans the motion plus 1 m (3-6 m), so 1024 gives
 * 3-6 mm texels, finer than PCF's blur shows; 2048 quadrupled the shadow pass for nothing.
 */
const SHADOW_MAP_SIZE = 1024;

/**
 * Without a GPU, WebGL runs on the CPU (SwiftShader, llvmpipe), where every pixel costs CPU
 * time that inference and input need. There the stage drops MSAA, renders 1 pixel per CSS
 * pixel and halves the shadow map: the picture stays readable and a frame costs far less.
 */
const SOFTWARE = { pixelRatio: 1, shadowMapSize: 512 } as const;
const SOFTWARE_RENDERER = /swiftshader|llvmpipe|softpipe|software|basic render/i;

/** The renderer string of this browser's WebGL, from a throwaway context (antialias is fixed at creation). */
export function usesSoftwareWebGL(): boolean {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return false;
  const name = String(gl.getParameter(gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return SOFTWARE_RENDERER.test(name);
}

export interface Stage {
  readonly renderer: WebGLRenderer;
  readonly scene: Scene;
  readonly camera: PerspectiveCamera;
  readonly controls: OrbitControls;
  readonly sun: DirectionalLight;
  /** True on a CPU rasteriser (cheaper settings, see SOFTWARE). */
  readonly software: boolean;
  /** Renders with the container's current size. */
  render(): void;
  dispose(): void;
}

/** `onResize` runs after the canvas follows its container: resizing clears the canvas, so the caller redraws. */
export function createStage(container: HTMLElement, onResize: () => void): Stage {
  const software = usesSoftwareWebGL();
  const renderer = new WebGLRenderer({ antialias: !software, preserveDrawingBuffer: true });
  renderer.setPixelRatio(software ? SOFTWARE.pixelRatio : Math.min(window.devicePixelRatio || 1, MAX_PIXEL_RATIO));
  renderer.shadowMap.enabled = true;
  renderer.shadowMap.type = PCFShadowMap;
  renderer.toneMapping = ACESFilmicToneMapping;
  renderer.domElement.style.display = 'block';
  container.appendChild(renderer.domElement);

  const scene = new Scene();
  scene.background = new Color(BACKGROUND);
  scene.fog = new Fog(BACKGROUND, GROUND_SIZE_M * 0.25, GROUND_SIZE_M * 0.5);

  const camera = new PerspectiveCamera(40, 1, 0.05, GROUND_SIZE_M * 2);
  camera.position.set(2.8, 1.7, 4.2);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, 0.9, 0);
  controls.enableDamping = true;
  // Keep the camera above the floor: looking from below shows the ground's back face.
  controls.maxPolarAngle = Math.PI * 0.49;
  controls.update();

  scene.add(new HemisphereLight(0xffffff, 0x8d8a85, 1.6));
  const sun = new DirectionalLight(0xffffff, 2.4);
  sun.castShadow = true;
  const shadowMapSize = software ? SOFTWARE.shadowMapSize : SHADOW_MAP_SIZE;
  sun.shadow.mapSize.set(shadowMapSize, shadowMapSize);
  sun.shadow.bias = -0.0005;
  sun.shadow.normalBias = 0.02;
  scene.add(sun, sun.target);
  fitShadow(sun, 0, 0, 3);

  const groundGeometry = new PlaneGeometry(GROUND_SIZE_M, GROUND_SIZE_M);
  const grid = gridTexture(renderer.capabilities.getMaxAnisotropy());
  const groundMaterial = new MeshStandardMaterial({ color: 0xffffff, map: grid, roughness: 0.95 });
  const ground = new Mesh(groundGeometry, groundMaterial);
  ground.rotation.x = -Math.PI / 2;
  ground.receiveShadow = true;
  scene.add(ground);

  const resize = () => {
    const width = Math.max(container.clientWidth, 1);
    const height = Math.max(container.clientHeight, 1);
    renderer.setSize(width, height, false);
    renderer.domElement.style.width = '100%';
    renderer.domElement.style.height = '100%';
    camera.aspect = width / height;
    camera.updateProjectionMatrix();
  };
  resize();
  const observer = new ResizeObserver(() => {
    resize();
    onResize();
  });
  observer.observe(container);

  return {
    renderer, scene, camera, controls, sun, software,
    render: () => renderer.render(scene, camera),
    dispose: () => {
      observer.disconnect();
      controls.dispose();
      groundGeometry.dispose();
      groundMaterial.dispose();
      grid.dispose();
      sun.shadow.dispose();
      renderer.dispose();
      renderer.domElement.remove();
    },
  };
}

/**
 * A 1 m grid as a repeating texture on the floor. A texture rather than GridHelper lines:
 * it is filtered (no shimmering) and software rasterizers (SwiftShader) drop GL lines
 * that pass behind the camera, which hid the near grid in headless checks.
 */
function gridTexture(anisotropy: number): DataTexture {
  const n = GRID_TILE_TEXELS;
  const texels = new Uint8Array(n * n * 4);
  for (let y = 0; y < n; y++) {
    for (let x = 0; x < n; x++) {
      const shade = x < GRID_LINE_TEXELS || y < GRID_LINE_TEXELS ? GRID_LINE_SHADE : GRID_FLOOR_SHADE;
      texels.set([shade, shade, shade, 255], (y * n + x) * 4);
    }
  }
  const texture = new DataTexture(texels, n, n);
  texture.wrapS = texture.wrapT = RepeatWrapping;
  texture.repeat.set(GROUND_SIZE_M, GROUND_SIZE_M);
  texture.minFilter = LinearMipmapLinearFilter;
  texture.generateMipmaps = true;
  texture.anisotropy = anisotropy;
  texture.colorSpace = SRGBColorSpace;
  texture.needsUpdate = true;
  return texture;
}

/** Aims the sun at (x, z) on the floor with a shadow box that covers `radius_m` around it. */
export function fitShadow(sun: DirectionalLight, x: number, z: number, radius_m: number): void {
  const r = Math.max(radius_m, 1);
  sun.target.position.set(x, 0, z);
  sun.position.set(x + SUN_DIRECTION[0] * 4 * r, SUN_DIRECTION[1] * 4 * r, z + SUN_DIRECTION[2] * 4 * r);
  const box = sun.shadow.camera;
  box.left = -r; box.right = r; box.top = r; box.bottom = -r;
  box.near = 0.1;
  box.far = 10 * r;
  box.updateProjectionMatrix();
  sun.target.updateMatrixWorld();
}
