// The live page: one EventSource on /events; each message (a snapshot, docs/viewer.md) replaces
// the drawing. A message that arrives while the previous one is still being drawn replaces the
// waiting one, so a slow page shows the newest state and never queues.
'use strict';
(function () {
  const view = new DfslamView(document.getElementById('view'));
  const canvas = document.getElementById('image');
  const ctx = canvas.getContext('2d');
  let waiting = null, drawing = false, last = null;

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
    const drawn = view.update(m.scene);
    drawImage(m, function (keypoints) {
      DfslamPublishDrawn(drawn, 'frame=' + c.frames + ' keypoints=' + keypoints + ' map_keyframes=' +
          c.keyframes + ' map_points=' + c.map_points + ' final=' + (m.final ? 1 : 0));
      drawing = false;
      if (waiting) { const next = waiting; waiting = null; show(next); }
    });
  }

  document.getElementById('graph').addEventListener('change', function (e) {
    view.graph = e.target.value;
    if (last) view.update(last.scene);
  });
  const source = new EventSource('events');
  source.onmessage = function (e) {
    last = JSON.parse(e.data);
    if (drawing) waiting = last; else show(last);
  };
  source.onerror = function () {
    document.getElementById('state').textContent = 'disconnected (the run may have ended)';
  };
})();
