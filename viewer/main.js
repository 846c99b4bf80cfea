// The radiosity viewer: shows a baked GLB with its baked light (unlit materials, vertex
// colours), from the engine's camera file if one is given, else from the file's own camera.
//
// Query parameters: file (the GLB or glTF, required), camera (an engine camera JSON:
// eye, target, up, fov in degrees, width, height), width and height (override the size).
// When the first frame is drawn, window.radiosityRendered is set to true (for screenshots).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const params = new URLSearchParams(window.location.search);
const status = document.getElementById("status");

function fail(message) {
  status.textContent = `error: ${message}`;
  window.radiosityError = message;
}

async function engineCamera(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response.json();
}

function lookAtCamera(c, width, height, near, far) {
  const camera = new THREE.PerspectiveCamera(c.fov ?? 45, width / height, near, far);
  camera.position.fromArray(c.eye);
  camera.up.fromArray(c.up ?? [0, 1, 0]);
  camera.lookAt(new THREE.Vector3().fromArray(c.target));
  return camera;
}

async function main() {
  const file = params.get("file");
  if (!file) return fail("no ?file=PATH.glb given");
  const gltf = await new GLTFLoader().loadAsync(file);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const size = box.getSize(new THREE.Vector3()).length() || 1;
  const near = size * 1e-4;
  const far = size * 100;

  let camera;
  let width = 512;
  let height = 512;
  if (params.get("camera")) {
    const c = await engineCamera(params.get("camera"));
    width = c.width ?? width;
    height = c.height ?? height;
    width = Number(params.get("width") ?? width);
    height = Number(params.get("height") ?? height);
    camera = lookAtCamera(c, width, height, near, far);
  } else if (gltf.cameras.length > 0) {
    camera = gltf.cameras[0];
    const extras = camera.userData ?? {};
    width = Number(params.get("width") ?? extras.width ?? width);
    height = Number(params.get("height") ?? extras.height ?? height);
    camera.aspect = width / height;
    camera.near = near;
    camera.far = far;
    camera.updateProjectionMatrix();
  } else {
    width = Number(params.get("width") ?? width);
    height = Number(params.get("height") ?? height);
    const centre = box.getCenter(new THREE.Vector3());
    camera = lookAtCamera(
      { eye: [centre.x, centre.y, centre.z + size], target: centre.toArray(), fov: 45 },
      width, height, near, far);
  }

  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  renderer.toneMapping = THREE.NoToneMapping;
  document.body.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0, 0, 0);
  scene.add(gltf.scene);
  renderer.render(scene, camera);
  const extras = gltf.asset.extras ?? {};
  status.textContent = `${extras.scene ?? file}: ${extras.method ?? "?"}, ${extras.samples ?? "?"} samples, residual ${extras.residual ?? "?"}`;
  window.radiosityRendered = true;
}

main().catch((e) => fail(e.message ?? String(e)));
