// The live page: one EventSource on /events; each message (a snapshot, docs/viewer.md) replaces
// the drawing (the map only when the snapshot includes it, at most twice a second; else the
// trajectory, camera and image). A message that arrives while the previous one is still being
// drawn replaces the waiting one, so a slow page shows the newest state and never queues.
'use strict';
(function () {
  const view = new DfslamView(document.getElementById('view'));
  const canvas = document.getElementById('image');
  const ctx = canvas.getContext('2d');
  let waiting = null, drawing = false, last = null;
  // What the last snapshot with the map drew, and that map's sizes (for the test hook).
  let drawnMap = null, mapCounts = null;

  function drawImage(m, done) {
    const keypoints = function () {
      let n = 0;
      for (let i = 0; i + 2 < m.keypoints.length; i += 3) {
        ctx.strokeStyle = m.keypoints[i + 2] ? '#33ff33' : '#ff9933';
        ctx.strokeRect(m.keypoints[i] - 2, m.keypoints[i + 1] - 2, 5, 5);
        ++n;
      }
      return n;
    };
    if (!m.image) { done(keypoints()); return; }
    const img = new Image();
    img.onload = function () {
      canvas.width = m.width; canvas.height = m.height;
      ctx.drawImage(img, 0, 0);
      done(keypoints());
    };
    img.onerror = function () { done(keypoints()); };
    img.src = m.image;
  }

  function show(m) {
    drawing = true;
    const st = document.getElementById('state');
    st.textContent = m.state + (m.final ? ' (run finished)' : '');
    st.className = m.state === 'tracking' ? 'ok' : (m.state === 'lost' ? 'bad' : '');
    document.getElementById('fps').textContent = m.fps.toFixed(1) + ' fps, ' + m.tracking_ms.toFixed(1) + ' ms';
    const c = m.counters;
    document.getElementById('counters').textContent = 'frame ' + c.frames + ', tracked ' + c.tracked +
        ', keyframes ' + c.keyframes + ', points ' + c.map_points + ', loops ' + c.loops_closed +
        ', relocalizations ' + c.relocalizations + ', resets ' + c.resets;
    document.getElementById('events').textContent = m.events.map(function (e) {
      return 'frame ' + e.frame + ': ' + e.text;
    }).join('\n');
    if (m.map_included) {
      drawnMap = view.update(m.scene);
      mapCounts = {keyframes: c.keyframes, points: c.map_points};
      last = m;
    } else if (drawnMap) {
      drawnMap.poses = view.updateMotion(m.scene);
    }
    drawImage(m, function (keypoints) {
      if (drawnMap) {
        DfslamPublishDrawn(drawnMap, 'frame=' + c.frames + ' keypoints=' + keypoints + ' map_keyframes=' +
            mapCounts.keyframes + ' map_points=' + mapCounts.points + ' final=' + (m.final ? 1 : 0));
      }
      drawing = false;
      if (waiting) { const next = waiting; waiting = null; show(next); }
    });
  }

  document.getElementById('graph').addEventListener('change', function (e) {
    view.graph = e.target.value;
    if (last) drawnMap = view.update(last.scene);
  });
  const source = new EventSource('events');
  source.onmessage = function (e) {
    const m = JSON.parse(e.data);
    // A waiting snapshot with the map is not replaced by one without it.
    if (!drawing) show(m);
    else if (m.map_included || !waiting || !waiting.map_included) waiting = m;
  };
  source.onerror = function () {
    document.getElementById('state').textContent = 'disconnected (the run may have ended)';
  };
})();
