// Draws a dfslam scene (the JSON of dfslam::viewer::SceneToJson, schema in docs/viewer.md) with
// three.js (global THREE, r111 from Debian's libjs-three, and THREE.OrbitControls). Shared by the
// live viewer page and the offline report. Coordinates are the map's world (the first camera:
// x right, y down, z forward), so the view's "up" is -y.
'use strict';

function DfslamView(container) {
  // No antialiasing: without a GPU (software WebGL) multisampling costs most of the drawing time.
  this.renderer = new THREE.WebGLRenderer({antialias: false});
  this.renderer.setPixelRatio(window.devicePixelRatio || 1);
  this.renderer.setClearColor(0x15181d);
  container.appendChild(this.renderer.domElement);
  this.container = container;
  this.camera = new THREE.PerspectiveCamera(60, 1, 0.01, 1000);
  this.camera.up.set(0, -1, 0);
  this.controls = new THREE.OrbitControls(this.camera, this.renderer.domElement);
  this.scene = new THREE.Scene();
  this.groups = {};
  this.userMoved = false;  // the view follows the map until the user moves it
  this.graph = 'covisibility';  // 'covisibility' | 'essential' | 'none'
  this.resize();
  const self = this;
  window.addEventListener('resize', function () { self.resize(); self.render(); });
  this.controls.addEventListener('change', function () { self.render(); });
  this.controls.addEventListener('start', function () { self.userMoved = true; });
}

DfslamView.prototype.resize = function () {
  const w = this.container.clientWidth || 800, h = this.container.clientHeight || 600;
  this.renderer.setSize(w, h);
  this.camera.aspect = w / h;
  this.camera.updateProjectionMatrix();
};

DfslamView.prototype.render = function () {
  this.renderer.render(this.scene, this.camera);
};

// Replaces the object drawn under `name` (disposing the old geometry).
DfslamView.prototype.put = function (name, object) {
  const old = this.groups[name];
  if (old) {
    this.scene.remove(old);
    if (old.geometry) old.geometry.dispose();
  }
  this.groups[name] = object;
  if (object) this.scene.add(object);
};

function DfslamGeometry(positions, colors) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  if (colors) g.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
  return g;
}

// Blue (2 observations) to red (>= 10): the same ramp as the PLY export (PointColour).
function DfslamObservationColour(n) {
  const t = Math.min(1, Math.max(0, (n - 2) / 8));
  return [(40 + 215 * t) / 255, 90 / 255, (255 - 215 * t) / 255];
}

// Green (0) -> yellow -> red (max): the ATE colour of a trajectory pose; grey when unknown (< 0).
function DfslamErrorColour(e, max) {
  if (!(e >= 0)) return [0.6, 0.6, 0.6];
  const t = max > 0 ? Math.min(1, e / max) : 0;
  return t < 0.5 ? [2 * t, 0.8, 0.1] : [1, 0.8 * (2 - 2 * t), 0.1];
}

// Rotates v by the quaternion (qx, qy, qz, qw) and adds t: world_from_cam * v.
function DfslamTransform(p, v) {
  const q = new THREE.Quaternion(p[3], p[4], p[5], p[6]);
  return new THREE.Vector3(v[0], v[1], v[2]).applyQuaternion(q).add(new THREE.Vector3(p[0], p[1], p[2]));
}

// 8 line segments (centre to the 4 image corners, and the image rectangle) at depth `size`.
function DfslamFrustum(pose, k, size, out) {
  const w = k[4] || 2 * k[2], h = k[5] || 2 * k[3];
  const corners = [[0, 0], [w, 0], [w, h], [0, h]].map(function (c) {
    return DfslamTransform(pose, [(c[0] - k[2]) / k[0] * size, (c[1] - k[3]) / k[1] * size, size]);
  });
  const o = DfslamTransform(pose, [0, 0, 0]);
  for (let i = 0; i < 4; ++i) {
    const a = corners[i], b = corners[(i + 1) % 4];
    out.push(o.x, o.y, o.z, a.x, a.y, a.z, a.x, a.y, a.z, b.x, b.y, b.z);
  }
}

// The box to frame: cameras and trajectory, and the 5-95 % range of the points on each axis
// (a few far points must not shrink the view).
DfslamView.prototype.sceneSize = function (s) {
  const box = new THREE.Box3();
  for (let i = 0; i + 2 < s.trajectory.length; i += 3) box.expandByPoint(new THREE.Vector3(s.trajectory[i], s.trajectory[i + 1], s.trajectory[i + 2]));
  for (let i = 0; i < s.keyframe_poses.length; i += 7) box.expandByPoint(new THREE.Vector3(s.keyframe_poses[i], s.keyframe_poses[i + 1], s.keyframe_poses[i + 2]));
  const n = s.points.length / 3;
  if (n >= 20) {
    const lo = [], hi = [];
    for (let axis = 0; axis < 3; ++axis) {
      const v = [];
      for (let i = 0; i < n; ++i) v.push(s.points[3 * i + axis]);
      v.sort(function (a, b) { return a - b; });
      lo.push(v[Math.floor(0.05 * n)]);
      hi.push(v[Math.floor(0.95 * n)]);
    }
    box.expandByPoint(new THREE.Vector3(lo[0], lo[1], lo[2]));
    box.expandByPoint(new THREE.Vector3(hi[0], hi[1], hi[2]));
  }
  return box;
};

// Draws scene `s`; returns what was drawn: {points, keyframes, poses, edges}.
DfslamView.prototype.update = function (s) {
  const box = this.sceneSize(s);
  const extent = box.isEmpty() ? 1 : Math.max(0.2, box.getSize(new THREE.Vector3()).length());
  const frustum = 0.04 * extent;
  this.frustumSize = frustum;
  this.intrinsics = s.keyframe_intrinsics.slice(0, 6);
  const drawn = {points: 0, keyframes: 0, poses: 0, edges: 0};

  const pc = [];
  for (let i = 0; i < s.points.length / 3; ++i) {
    const c = s.point_local[i] ? [1, 0.15, 0.15] : DfslamObservationColour(s.point_observations[i]);
    pc.push(c[0], c[1], c[2]);
  }
  const points = new THREE.Points(DfslamGeometry(s.points, pc),
      new THREE.PointsMaterial({size: 2, sizeAttenuation: false, vertexColors: THREE.VertexColors}));
  this.put('points', points);
  drawn.points = points.geometry.attributes.position.count;

  const fr = [];
  for (let i = 0; i * 7 < s.keyframe_poses.length; ++i) {
    DfslamFrustum(s.keyframe_poses.slice(7 * i, 7 * i + 7), s.keyframe_intrinsics.slice(6 * i, 6 * i + 6), frustum, fr);
  }
  const frusta = new THREE.LineSegments(DfslamGeometry(fr), new THREE.LineBasicMaterial({color: 0x4f8cff}));
  this.put('keyframes', frusta);
  drawn.keyframes = frusta.geometry.attributes.position.count / 16;

  drawn.edges = this.drawGraph(s);
  drawn.poses = this.drawTrajectory(s);
  this.drawCurrent(s, frustum);
  if (!this.userMoved && !box.isEmpty()) {
    const c = box.getCenter(new THREE.Vector3());
    this.controls.target.copy(c);
    // Behind the first camera and above it (y points down), looking at the middle of the map.
    this.camera.position.set(c.x + 0.15 * extent, c.y - 0.55 * extent, c.z - 0.75 * extent);
    this.controls.update();
  }
  this.render();
  return drawn;
};

// A snapshot without the map (live viewer): only the trajectory and the current camera change.
DfslamView.prototype.updateMotion = function (s) {
  const poses = this.drawTrajectory(s);
  this.drawCurrent(s, this.frustumSize || 0.05);
  this.render();
  return poses;
};

DfslamView.prototype.drawGraph = function (s) {
  const edges = this.graph === 'none' ? [] : (this.graph === 'essential' ? s.essential : s.covisibility);
  const g = [];
  for (let i = 0; i < edges.length; i += 3) {
    const a = 7 * edges[i], b = 7 * edges[i + 1];
    g.push(s.keyframe_poses[a], s.keyframe_poses[a + 1], s.keyframe_poses[a + 2],
           s.keyframe_poses[b], s.keyframe_poses[b + 1], s.keyframe_poses[b + 2]);
  }
  const colour = this.graph === 'essential' ? 0xc678dd : 0x3fbf7f;
  this.put('graph', new THREE.LineSegments(DfslamGeometry(g),
      new THREE.LineBasicMaterial({color: colour, transparent: true, opacity: 0.5})));
  return g.length / 6;
};

DfslamView.prototype.drawTrajectory = function (s) {
  const n = s.trajectory.length / 3;
  const errors = s.trajectory_error || [];
  let max = 0;
  for (let i = 0; i < errors.length; ++i) max = Math.max(max, errors[i]);
  const colours = [];
  for (let i = 0; i < n; ++i) {
    const c = errors.length === n ? DfslamErrorColour(errors[i], max) : [1, 0.85, 0.2];
    colours.push(c[0], c[1], c[2]);
  }
  const line = new THREE.Line(DfslamGeometry(s.trajectory, colours),
      new THREE.LineBasicMaterial({vertexColors: THREE.VertexColors}));
  this.put('trajectory', line);
  const gt = s.ground_truth || [];
  this.put('ground_truth', gt.length ? new THREE.Line(DfslamGeometry(gt),
      new THREE.LineDashedMaterial({color: 0xdddddd, dashSize: 0.02, gapSize: 0.02})) : null);
  if (gt.length) this.groups.ground_truth.computeLineDistances();
  return line.geometry.attributes.position.count;
};

DfslamView.prototype.drawCurrent = function (s, size) {
  const k = s.keyframe_intrinsics.length >= 6 ? s.keyframe_intrinsics.slice(0, 6) : this.intrinsics;
  if (!s.current_pose || !k || k.length < 6) { this.put('current', null); return; }
  const fr = [];
  DfslamFrustum(s.current_pose, k, 1.5 * size, fr);
  this.put('current', new THREE.LineSegments(DfslamGeometry(fr), new THREE.LineBasicMaterial({color: 0x00ff66})));
};

// The test hook: what was drawn, in an element and the title (read by tests/viewer/browser_test.py).
function DfslamPublishDrawn(drawn, extra) {
  const text = 'points=' + drawn.points + ' keyframes=' + drawn.keyframes + ' poses=' + drawn.poses +
      ' edges=' + drawn.edges + (extra ? ' ' + extra : '');
  const el = document.getElementById('dfslam-drawn');
  if (el) el.textContent = text;
  document.title = 'dfslam ' + text;
}
