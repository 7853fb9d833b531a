// The interactive maps of report.html (crates/dicurve/src/report/interactive.rs): plain
// script, no library, nothing fetched. Data: the JSON of report/embedded_data.rs (grid, frames,
// each component quantised to 16 bits with its lo and scale, byte planes deflated and base64'd).
// Coordinates: image px of the reference frame, pixel (i, j) centred at x = i, y = j, y down;
// grid point (i, j) at (x0 + i·step, y0 + j·step).
(function () {
  'use strict';
  const $ = (id) => document.getElementById(id);
  const D = JSON.parse($('dicurve-data').textContent);
  const LUT = JSON.parse($('dicurve-viridis').textContent).map((h) => [
    parseInt(h.slice(1, 3), 16), parseInt(h.slice(3, 5), 16), parseInt(h.slice(5, 7), 16)]);
  const [X0, Y0, STEP, NX, NY] = D.grid;
  const N = NX * NY;
  const SCALE = D.pxPerMm; // px per mm, or null
  // the stored components, then the principal strains the page derives from the tensor
  const COMPS = D.components.concat([
    { key: 'e1', label: 'e1 (principal)', unit: '1', sigma: '', derived: true },
    { key: 'e2', label: 'e2 (principal)', unit: '1', sigma: '', derived: true }]);
  const CI = {};
  COMPS.forEach((c, k) => { CI[c.key] = k; });
  const W = D.size[0] || X0 + NX * STEP, H = D.size[1] || Y0 + NY * STEP;
  const NO_VALUE = 65535;
  // the components the selector offers: every stored one, then the point status
  const CHOICES = COMPS.map((c) => c.key).concat(['status']);
  // `dicurve profile --component` names of the components it can follow
  const PROFILE_CLI = { u: 'u', v: 'v', exx: 'exx', eyy: 'eyy', exy: 'exy' };

  const st = {
    frame: 0, comp: 'eyy', frame2: 0, comp2: 'eyy', compare: false, smooth: false, mapAlpha: 1,
    fixed: true, custom: {}, tool: 'probe', z: 1, vx: 0, vy: 0, cursor: -1, probes: [],
    profile: null, shapes: [], poly: null, drag: null,
  };
  let frames = []; // decoded: {values: [Float64Array per component], status: Uint8Array}

  async function inflate(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }

  // embedded_data.rs: a 16-bit component v = lo + code · scale (65535: none), an 8-bit σ
  // σ = exp(lo + code · scale) (255: none); e1, e2 the eigenvalues of (E_xx, E_yy, E_xy)
  async function decode(f) {
    const b = await inflate(f.data);
    const size = D.components.reduce((a, c) => a + (c.log8 ? 1 : 2), 1) * N;
    if (b.length !== size) throw new Error('report data: ' + b.length + ' bytes, ' + size + ' expected');
    let at = 0;
    const values = D.components.map((c, k) => {
      const [lo, scale] = f.quant[k];
      const out = new Float64Array(N);
      if (c.log8) {
        for (let p = 0; p < N; p++) out[p] = b[at + p] === 255 ? NaN : Math.exp(lo + b[at + p] * (scale || 0));
        at += N;
      } else {
        const hi = b.subarray(at, at + N), lb = b.subarray(at + N, at + 2 * N);
        for (let p = 0; p < N; p++) {
          const code = (hi[p] << 8) | lb[p];
          out[p] = code === NO_VALUE ? NaN : lo + code * (scale || 0);
        }
        at += 2 * N;
      }
      return out;
    });
    const [xx, yy, xy] = ['exx', 'eyy', 'exy'].map((c) => values[CI[c]]);
    const e1 = new Float64Array(N), e2 = new Float64Array(N);
    for (let p = 0; p < N; p++) {
      const m = 0.5 * (xx[p] + yy[p]), r = Math.hypot(0.5 * (xx[p] - yy[p]), xy[p]);
      e1[p] = m + r; e2[p] = m - r;
    }
    values.push(e1, e2);
    return { values, status: b.slice(at) };
  }

  // ---- numbers -------------------------------------------------------------------------
  // the bound of a decoded value against field.csv's (embedded_data.rs): half the step of a
  // 16-bit component, the sum of the tensor's bounds for e1, e2, a factor exp(± step / 2) of a σ
  function bound(comp, fi) {
    const c = COMPS[CI[comp]];
    if (c.derived) return bound('exx', fi) + bound('eyy', fi) + bound('exy', fi);
    return (D.frames[fi].quant[CI[comp]][1] || 0) / 2;
  }
  const boundAt = (comp, fi, v) => (COMPS[CI[comp]].log8 ? Math.abs(v) * Math.expm1(bound(comp, fi)) : bound(comp, fi));
  // decimals shown: a σ to two significant digits; a value with its last digit no finer than
  // twice its bound and no finer than field.csv's 6 decimals
  function decimals(comp, fi, v) {
    if (COMPS[CI[comp]].log8) return Number.isFinite(v) && v > 0 ? Math.max(0, 1 - Math.floor(Math.log10(v))) : 6;
    const s = 2 * bound(comp, fi);
    if (!(s > 0)) return 6;
    return Math.max(0, Math.min(6, Math.floor(-Math.log10(s))));
  }
  const fmt = (v, d) => (Number.isFinite(v) ? v.toFixed(d) : '–');
  const unitOf = (comp) => (comp === 'status' ? '' : COMPS[CI[comp]].unit === '1' ? '' : COMPS[CI[comp]].unit);
  const labelOf = (comp) => (comp === 'status' ? 'status' : COMPS[CI[comp]].label);
  const frameName = (fi) => {
    const f = D.frames[fi];
    return f.file + (f.kv != null ? ' (' + f.kv.toFixed(2) + ' kV)' : '');
  };

  function percentile(sorted, q) {
    if (!sorted.length) return NaN;
    const r = q * (sorted.length - 1), a = Math.floor(r), b = Math.ceil(r);
    return sorted[a] + (sorted[b] - sorted[a]) * (r - a);
  }
  const autoRanges = {};
  // the 1st to 99th percentile of a component over every frame (fi < 0) or one frame
  function autoRange(comp, fi) {
    const key = comp + ':' + fi;
    if (autoRanges[key]) return autoRanges[key];
    const all = [];
    (fi < 0 ? frames : [frames[fi]]).forEach((f) => f.values[CI[comp]].forEach((v) => { if (Number.isFinite(v)) all.push(v); }));
    all.sort((a, b) => a - b);
    let r = [percentile(all, 0.01), percentile(all, 0.99)];
    if (!(r[1] > r[0])) r = [r[0] - 1e-12, r[0] + 1e-12];
    if (!Number.isFinite(r[0])) r = [0, 1];
    autoRanges[key] = r;
    return r;
  }
  function range(comp, fi) {
    if (st.custom[comp]) return st.custom[comp];
    return autoRange(comp, st.fixed ? -1 : fi);
  }

  // ---- the bilinear sample and the line profile: strain/profile.rs, line for line -------
  // sample: grid coordinates gx = (x − x0)/step, gy likewise; outside [−1e−9, n − 1 + 1e−9]
  // NaN; the four corners weighted (1 − fx)(1 − fy) …, a corner with zero weight, outside the
  // grid or NaN left out and the others renormalised; NaN when the weights sum to ≤ 1e−12.
  function sample(vals, x, y) {
    const gx = (x - X0) / STEP, gy = (y - Y0) / STEP, mx = NX - 1, my = NY - 1;
    if (!(gx >= -1e-9 && gy >= -1e-9 && gx <= mx + 1e-9 && gy <= my + 1e-9)) return NaN;
    const cx = Math.min(Math.max(gx, 0), mx), cy = Math.min(Math.max(gy, 0), my);
    const i0 = Math.floor(cx), j0 = Math.floor(cy), fx = cx - i0, fy = cy - j0;
    let sw = 0, sv = 0;
    for (const [di, wx] of [[0, 1 - fx], [1, fx]]) {
      for (const [dj, wy] of [[0, 1 - fy], [1, fy]]) {
        const w = wx * wy;
        if (w <= 0) continue;
        const i = i0 + di, j = j0 + dj;
        if (i >= NX || j >= NY) continue;
        const v = vals[j * NX + i];
        if (Number.isFinite(v)) { sw += w; sv += w * v; }
      }
    }
    return sw > 1e-12 ? sv / sw : NaN;
  }
  // The sampling rule of `dicurve profile` (strain::profile::line_profile): h = step/2;
  // stations at d = k·h for k = 0 .. floor(len/h), plus d = len when len − last > 1e−9; at each
  // station samples at offsets a·h, a = −A .. A with A = floor(width/2/h), along the normal
  // (−t_y, t_x) of the unit direction t; the station's value is the mean of its finite samples
  // (NaN without one).
  function lineProfile(vals, from, to, width) {
    const dx = to[0] - from[0], dy = to[1] - from[1], len = Math.sqrt(dx * dx + dy * dy);
    if (!(len > 0)) return [];
    const h = STEP / 2, stations = Math.floor(len / h) + 1, across = Math.floor(width / 2 / h);
    const tx = dx / len, ty = dy / len, nx = -ty, ny = tx;
    const dists = [];
    for (let k = 0; k < stations; k++) dists.push(k * h);
    if (len - dists[stations - 1] > 1e-9) dists.push(len);
    return dists.map((d) => {
      const px = from[0] + tx * d, py = from[1] + ty * d;
      let n = 0, s = 0;
      for (let a = -across; a <= across; a++) {
        const o = a * h, v = sample(vals, px + nx * o, py + ny * o);
        if (Number.isFinite(v)) { n++; s += v; }
      }
      return [d, n > 0 ? s / n : NaN];
    });
  }

  // ---- ROI shapes: correlate/shapes.rs ---------------------------------------------------
  // rectangle x0 ≤ x < x1, y0 ≤ y < y1; circle (x − cx)² + (y − cy)² ≤ r²; polygon even–odd
  // with a ray toward +x, an edge counting when one end is above y and the other at or below
  function contains(s, x, y) {
    if (s.shape === 'rectangle') { const r = s.rect; return x >= r[0] && x < r[2] && y >= r[1] && y < r[3]; }
    if (s.shape === 'circle') return (x - s.centre[0]) ** 2 + (y - s.centre[1]) ** 2 <= s.radius * s.radius;
    let inside = false;
    const p = s.points;
    for (let k = 0; k < p.length; k++) {
      const a = p[k], b = p[(k + 1) % p.length];
      if ((a[1] > y) !== (b[1] > y)) {
        const t = (y - a[1]) / (b[1] - a[1]);
        if (x < a[0] + t * (b[0] - a[0])) inside = !inside;
      }
    }
    return inside;
  }
  // the grid points whose centre the shapes leave out (in order; the first a cut: start full)
  function outsidePoints() {
    if (!st.shapes.length) return [];
    const out = [];
    for (let p = 0; p < N; p++) {
      const x = X0 + (p % NX) * STEP, y = Y0 + Math.floor(p / NX) * STEP;
      let inside = st.shapes[0].mode === 'cut';
      for (const s of st.shapes) if (contains(s, x, y)) inside = s.mode !== 'cut';
      if (!inside) out.push(p);
    }
    return out;
  }
  const r1 = (v) => Math.round(v * 10) / 10;
  const t1 = (v) => r1(v).toFixed(1);
  function roiToml() {
    if (!st.shapes.length) return '';
    let t = '# dicurve ROI drawn in report.html (px, reference frame): paste into capture.toml, or\n' +
      '# save as a file for --roi-file\n';
    for (const s of st.shapes) {
      t += '\n[[dic.shapes]]\nshape = "' + s.shape + '"\nmode = "' + s.mode + '"\n';
      if (s.shape === 'rectangle') t += 'rect = [' + s.rect.map(t1).join(', ') + ']\n';
      if (s.shape === 'polygon') t += 'points = [' + s.points.map((q) => '[' + t1(q[0]) + ', ' + t1(q[1]) + ']').join(', ') + ']\n';
      if (s.shape === 'circle') t += 'centre = [' + t1(s.centre[0]) + ', ' + t1(s.centre[1]) + ']\nradius = ' + t1(s.radius) + '\n';
    }
    return t;
  }

  // ---- drawing -----------------------------------------------------------------------------
  const maps = ['ex-map-a', 'ex-map-b'].map((id) => {
    const fig = $(id);
    const [canvas, cbar] = fig.querySelectorAll('canvas');
    return { fig, canvas, cbar, cap: fig.querySelector('figcaption'), layer: null, layerKey: '' };
  });
  const CW = 480, CH = Math.round(CW * H / W);
  const K0 = CW / W; // screen px per image px at zoom 1
  const refImg = new Image();
  const k = () => K0 * st.z;
  const toScreen = (x, y) => [(x + 0.5 - st.vx) * k(), (y + 0.5 - st.vy) * k()];
  const toImage = (sx, sy) => [sx / k() + st.vx - 0.5, sy / k() + st.vy - 0.5];
  const gridXY = (p) => [X0 + (p % NX) * STEP, Y0 + Math.floor(p / NX) * STEP];
  function nearestPoint(x, y) {
    const i = Math.round((x - X0) / STEP), j = Math.round((y - Y0) / STEP);
    return i >= 0 && j >= 0 && i < NX && j < NY ? j * NX + i : -1;
  }
  const colourOf = (v, lo, hi) => LUT[Math.max(0, Math.min(255, Math.round(255 * (v - lo) / (hi - lo))))];
  function statusRGB(s) {
    const h = D.statusColours[s] || '#000000';
    return [parseInt(h.slice(1, 3), 16), parseInt(h.slice(3, 5), 16), parseInt(h.slice(5, 7), 16)];
  }

  // the coloured layer of a frame's component: one pixel per grid point, or (smooth) F per
  // step of bilinearly sampled values between the grid points
  function layer(m, fi, comp) {
    const [lo, hi] = comp === 'status' ? [0, 1] : range(comp, fi);
    const smooth = st.smooth && comp !== 'status';
    const key = [fi, comp, lo, hi, smooth].join('|');
    if (m.layerKey === key) return m.layer;
    const f = frames[fi];
    const F = smooth ? Math.max(1, Math.min(8, Math.floor(Math.sqrt(1.5e6 / N)))) : 1;
    const w = smooth ? (NX - 1) * F : NX, h = smooth ? (NY - 1) * F : NY;
    const c = document.createElement('canvas');
    c.width = Math.max(1, w); c.height = Math.max(1, h);
    const ctx = c.getContext('2d');
    const img = ctx.createImageData(c.width, c.height);
    const vals = comp === 'status' ? null : f.values[CI[comp]];
    for (let b = 0; b < h; b++) {
      for (let a = 0; a < w; a++) {
        let rgb = null;
        if (!vals) rgb = statusRGB(f.status[b * NX + a]);
        else {
          const v = smooth ? sample(vals, X0 + (a + 0.5) / F * STEP, Y0 + (b + 0.5) / F * STEP) : vals[b * NX + a];
          if (Number.isFinite(v)) rgb = colourOf(v, lo, hi);
        }
        if (rgb) {
          const o = 4 * (b * c.width + a);
          img.data[o] = rgb[0]; img.data[o + 1] = rgb[1]; img.data[o + 2] = rgb[2]; img.data[o + 3] = 255;
        }
      }
    }
    ctx.putImageData(img, 0, 0);
    m.layer = { canvas: c, smooth };
    m.layerKey = key;
    return m.layer;
  }

  function drawMap(m, fi, comp) {
    const ctx = m.canvas.getContext('2d');
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, CW, CH);
    ctx.imageSmoothingEnabled = true;
    if (refImg.complete && refImg.naturalWidth) {
      const [sx, sy] = toScreen(-0.5, -0.5);
      ctx.drawImage(refImg, sx, sy, W * k(), H * k());
    }
    // the map over the reference, as opaque as the user sets it
    const L = layer(m, fi, comp);
    ctx.imageSmoothingEnabled = false;
    ctx.globalAlpha = st.mapAlpha;
    if (L.smooth) {
      const [sx, sy] = toScreen(X0, Y0);
      ctx.drawImage(L.canvas, sx, sy, (NX - 1) * STEP * k(), (NY - 1) * STEP * k());
    } else {
      const [sx, sy] = toScreen(X0 - STEP / 2, Y0 - STEP / 2);
      ctx.drawImage(L.canvas, sx, sy, NX * STEP * k(), NY * STEP * k());
    }
    ctx.globalAlpha = 1;
    overlays(ctx);
    colourBar(m, fi, comp);
    m.cap.textContent = labelOf(comp) + (unitOf(comp) ? ' (' + unitOf(comp) + ')' : '') + ', ' + frameName(fi);
  }

  function overlays(ctx) {
    const outside = st.shapes.length ? outsidePoints() : [];
    ctx.strokeStyle = 'rgba(255,255,255,0.9)';
    ctx.lineWidth = 1;
    const a = Math.max(2, 0.25 * STEP * k());
    for (const p of outside) {
      const [sx, sy] = toScreen(...gridXY(p));
      ctx.beginPath(); ctx.moveTo(sx - a, sy - a); ctx.lineTo(sx + a, sy + a);
      ctx.moveTo(sx - a, sy + a); ctx.lineTo(sx + a, sy - a); ctx.stroke();
    }
    const path = (pts, close) => {
      ctx.beginPath();
      pts.forEach((q, i) => { const [sx, sy] = toScreen(q[0], q[1]); if (i) ctx.lineTo(sx, sy); else ctx.moveTo(sx, sy); });
      if (close) ctx.closePath();
      ctx.stroke();
    };
    const shapes = st.shapes.slice();
    if (st.drag && st.drag.shape) shapes.push(st.drag.shape);
    for (const s of shapes) {
      ctx.strokeStyle = s.mode === 'cut' ? '#e41a1c' : '#00e5ff';
      ctx.lineWidth = 2;
      if (s.shape === 'rectangle') { const r = s.rect; path([[r[0], r[1]], [r[2], r[1]], [r[2], r[3]], [r[0], r[3]]], true); }
      if (s.shape === 'polygon') path(s.points, true);
      if (s.shape === 'circle') {
        const [sx, sy] = toScreen(s.centre[0], s.centre[1]);
        ctx.beginPath(); ctx.arc(sx, sy, s.radius * k(), 0, 2 * Math.PI); ctx.stroke();
      }
    }
    if (st.poly) { ctx.strokeStyle = '#ffd400'; ctx.lineWidth = 2; path(st.poly.points.concat(st.poly.hover ? [st.poly.hover] : []), false); }
    const pf = st.drag && st.drag.line ? st.drag.line : st.profile;
    if (pf) {
      ctx.strokeStyle = '#ff7f0e'; ctx.lineWidth = 2;
      path([pf.from, pf.to], false);
      if (pf.width > 0) {
        const dx = pf.to[0] - pf.from[0], dy = pf.to[1] - pf.from[1], l = Math.hypot(dx, dy) || 1;
        const ox = -dy / l * pf.width / 2, oy = dx / l * pf.width / 2;
        ctx.setLineDash([4, 3]); ctx.lineWidth = 1;
        path([[pf.from[0] + ox, pf.from[1] + oy], [pf.to[0] + ox, pf.to[1] + oy]], false);
        path([[pf.from[0] - ox, pf.from[1] - oy], [pf.to[0] - ox, pf.to[1] - oy]], false);
        ctx.setLineDash([]);
      }
    }
    st.probes.forEach((p, i) => {
      const [sx, sy] = toScreen(...gridXY(p));
      ctx.fillStyle = PALETTE[i % PALETTE.length]; ctx.strokeStyle = '#fff'; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(sx, sy, 5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = '#000'; ctx.font = 'bold 12px sans-serif'; ctx.fillText(String(i + 1), sx + 7, sy - 5);
    });
    if (st.cursor >= 0) {
      const [sx, sy] = toScreen(...gridXY(st.cursor)), hw = Math.max(3, STEP * k() / 2);
      ctx.strokeStyle = '#ff00ff'; ctx.lineWidth = 2; ctx.strokeRect(sx - hw, sy - hw, 2 * hw, 2 * hw);
    }
  }

  function colourBar(m, fi, comp) {
    const c = m.cbar;
    c.width = 78; c.height = CH;
    const ctx = c.getContext('2d');
    ctx.clearRect(0, 0, c.width, c.height);
    ctx.font = '11px sans-serif'; ctx.fillStyle = '#222';
    if (comp === 'status') {
      D.statuses.forEach((n, i) => {
        ctx.fillStyle = D.statusColours[i]; ctx.fillRect(2, 6 + 16 * i, 10, 10);
        ctx.fillStyle = '#222'; ctx.fillText(n, 15, 15 + 16 * i);
      });
      return;
    }
    const [lo, hi] = range(comp, fi), top = 10, len = CH - 20;
    for (let y = 0; y < len; y++) {
      const rgb = LUT[Math.round(255 * (1 - y / (len - 1)))];
      ctx.fillStyle = 'rgb(' + rgb.join(',') + ')'; ctx.fillRect(2, top + y, 14, 1);
    }
    ctx.strokeStyle = '#555'; ctx.strokeRect(2, top, 14, len);
    ctx.fillStyle = '#222';
    for (let t = 0; t <= 4; t++) {
      const v = lo + (hi - lo) * t / 4, y = top + len - len * t / 4;
      ctx.fillRect(16, y, 4, 1);
      ctx.fillText(v.toPrecision(3), 22, y + 4);
    }
  }

  // ---- the read-out and the panels ------------------------------------------------------------
  const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
  function valueText(fi, comp, p) {
    const f = frames[fi];
    if (comp === 'status') return { v: D.statuses[f.status[p]], s: '–', b: '' };
    const c = COMPS[CI[comp]], v = f.values[CI[comp]][p];
    const sv = c.sigma ? f.values[CI[c.sigma]][p] : NaN;
    const s = c.sigma ? fmt(sv, decimals(c.sigma, fi, sv)) : '–';
    const b = c.log8 ? 'stored to ±' + (100 * Math.expm1(bound(comp, fi))).toFixed(1) + ' %'
      : 'stored to ±' + bound(comp, fi).toExponential(1) + (c.unit === '1' ? '' : ' ' + c.unit);
    return { v: fmt(v, decimals(comp, fi, v)), s, b };
  }
  function readout() {
    const p = st.cursor;
    const set = (id, t) => { $(id).textContent = t; };
    if (p < 0) { ['ex-ro-x', 'ex-ro-y', 'ex-ro-value', 'ex-ro-sigma', 'ex-ro-status'].forEach((id) => set(id, '–')); set('ex-ro-b', ''); return; }
    const [x, y] = gridXY(p);
    const mm = (v) => (SCALE ? ' px (' + (v / SCALE).toFixed(4) + ' mm)' : ' px');
    set('ex-ro-x', x + mm(x));
    set('ex-ro-y', y + mm(y));
    const r = valueText(st.frame, st.comp, p);
    set('ex-ro-name', labelOf(st.comp));
    set('ex-ro-value', r.v);
    set('ex-ro-unit', unitOf(st.comp));
    set('ex-ro-sigma', r.s);
    set('ex-ro-status', D.statuses[frames[st.frame].status[p]]);
    set('ex-ro-frame', frameName(st.frame));
    set('ex-ro-bound', r.b);
    if (st.compare) {
      const q = valueText(st.frame2, st.comp2, p);
      set('ex-ro-b', '| second map: ' + labelOf(st.comp2) + ' = ' + q.v + ' ' + unitOf(st.comp2) + ' ± ' + q.s + ', ' + frameName(st.frame2));
    } else set('ex-ro-b', '');
  }

  const esc = (s) => String(s).replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');
  // a small SVG chart: series of [x, y] (NaN gaps), optional band half-widths, dashed flag
  function chart(series, xlabel, ylabel) {
    const w = 420, h = 240, l = 64, r = 10, t = 10, b = 36;
    const xs = [], ys = [];
    series.forEach((s) => s.points.forEach(([x, y], i) => {
      if (!Number.isFinite(y)) return;
      xs.push(x); ys.push(y);
      const e = s.band ? s.band[i] : 0;
      if (Number.isFinite(e)) { ys.push(y - e); ys.push(y + e); }
    }));
    if (!xs.length) return '<p class="ex-dim">no values</p>';
    let [x0, x1] = [Math.min(...xs), Math.max(...xs)], [y0, y1] = [Math.min(...ys), Math.max(...ys)];
    if (x1 === x0) { x0 -= 1; x1 += 1; }
    if (y1 === y0) { const d = Math.abs(y0) * 0.1 || 1e-9; y0 -= d; y1 += d; }
    const X = (x) => l + (w - l - r) * (x - x0) / (x1 - x0), Y = (y) => t + (h - t - b) * (1 - (y - y0) / (y1 - y0));
    let s = '<svg viewBox="0 0 ' + w + ' ' + h + '" style="width:100%;max-width:' + w + 'px;height:auto" role="img" font-size="11">';
    s += '<rect x="' + l + '" y="' + t + '" width="' + (w - l - r) + '" height="' + (h - t - b) + '" fill="none" stroke="#999"/>';
    for (let q = 0; q <= 4; q++) {
      const xv = x0 + (x1 - x0) * q / 4, yv = y0 + (y1 - y0) * q / 4;
      s += '<text x="' + X(xv) + '" y="' + (h - b + 14) + '" text-anchor="middle">' + xv.toPrecision(3) + '</text>';
      s += '<text x="' + (l - 4) + '" y="' + (Y(yv) + 4) + '" text-anchor="end">' + yv.toPrecision(3) + '</text>';
    }
    s += '<text x="' + ((l + w) / 2) + '" y="' + (h - 4) + '" text-anchor="middle">' + esc(xlabel) + '</text>';
    s += '<text x="12" y="' + ((t + h - b) / 2) + '" transform="rotate(-90 12 ' + ((t + h - b) / 2) + ')" text-anchor="middle">' + esc(ylabel) + '</text>';
    series.forEach((q, i) => {
      const col = q.colour || PALETTE[i % PALETTE.length];
      if (q.band) {
        let up = '', dn = '';
        q.points.forEach(([x, y], j) => {
          if (Number.isFinite(y) && Number.isFinite(q.band[j])) { up += X(x) + ',' + Y(y + q.band[j]) + ' '; dn = X(x) + ',' + Y(y - q.band[j]) + ' ' + dn; }
        });
        if (up) s += '<polygon points="' + up + dn + '" fill="' + col + '" fill-opacity="0.2" stroke="none"/>';
      }
      let d = '', pen = false;
      q.points.forEach(([x, y]) => {
        if (!Number.isFinite(y)) { pen = false; return; }
        d += (pen ? 'L' : 'M') + X(x).toFixed(1) + ' ' + Y(y).toFixed(1);
        pen = true;
      });
      s += '<path d="' + d + '" fill="none" stroke="' + col + '" stroke-width="1.5"' + (q.dash ? ' stroke-dasharray="5 3"' : '') + '/>';
      if (q.markers) q.points.forEach(([x, y]) => { if (Number.isFinite(y)) s += '<circle cx="' + X(x) + '" cy="' + Y(y) + '" r="3" fill="' + col + '"/>'; });
    });
    return s + '</svg>';
  }

  function probesPanel() {
    const byKv = D.frames.every((f) => f.kv != null);
    const xOf = (fi) => (byKv ? D.frames[fi].kv : fi + 1);
    if (!st.probes.length || st.comp === 'status') { $('ex-probes-chart').innerHTML = ''; return; }
    const c = COMPS[CI[st.comp]];
    const series = st.probes.map((p) => ({
      points: frames.map((f, fi) => [xOf(fi), f.values[CI[st.comp]][p]]),
      band: c.sigma ? frames.map((f) => f.values[CI[c.sigma]][p]) : null,
      markers: true,
    }));
    const legend = st.probes.map((p, i) => {
      const [x, y] = gridXY(p);
      return '<span style="color:' + PALETTE[i % PALETTE.length] + '">● ' + (i + 1) + ': (' + x + ', ' + y + ') px</span>';
    }).join(' ');
    $('ex-probes-note').textContent = labelOf(st.comp) + ' at each pinned point in every frame' + (c.sigma ? ', shaded ±σ' : '') + '.';
    $('ex-probes-chart').innerHTML = chart(series, byKv ? 'applied voltage (kV)' : 'front frame', labelOf(st.comp) + (unitOf(st.comp) ? ' (' + unitOf(st.comp) + ')' : '')) + '<div>' + legend + '</div>';
  }

  function profilePanel() {
    const pf = st.profile;
    if (!pf || st.comp === 'status') { $('ex-pf-chart').innerHTML = ''; $('ex-pf-csv').value = ''; $('ex-pf-cmd').textContent = ''; return; }
    const c = COMPS[CI[st.comp]], f = frames[st.frame];
    const prof = lineProfile(f.values[CI[st.comp]], pf.from, pf.to, pf.width);
    const sig = c.sigma ? lineProfile(f.values[CI[c.sigma]], pf.from, pf.to, pf.width) : null;
    const unit = SCALE ? 'mm' : 'px', dv = (d) => (SCALE ? d / SCALE : d);
    const series = [{ points: prof.map(([d, v]) => [dv(d), v]), band: sig ? sig.map(([, s]) => 2 * s) : null }];
    // the FE prediction: the capture's FE profiles compared along a stiffener line, when the
    // drawn line is that line (same end points and band) and the component is E_yy
    const line = (D.lines || []).find((l) => Math.hypot(l.from[0] - pf.from[0], l.from[1] - pf.from[1]) < 0.051 &&
      Math.hypot(l.to[0] - pf.to[0], l.to[1] - pf.to[1]) < 0.051 && Math.abs(l.width - pf.width) < 1e-9);
    const fe = line && st.comp === 'eyy' ? line.fe.filter((f) => f.frame === D.frames[st.frame].file) : [];
    for (const f of fe) {
      const pts = (ys) => f.distance_px.map((d, i) => [dv(d), ys[i] == null ? NaN : ys[i]]);
      series.push({ points: pts(f.levelled), colour: '#000000' });
      series.push({ points: pts(f.raw), colour: '#d62728', dash: true });
    }
    const feNote = fe.length ? '; black: ' + esc(fe.map((f) => f.label).join(', ')) + ' levelled (through the same subsets, step, window and band), red dashed: raw'
      : line && st.comp === 'eyy' ? '; no FE profile compared with this frame along “' + esc(line.name) + '”'
        : '; FE predictions are shown for E_yy along the stiffener lines (buttons above), where the capture has FE profiles';
    $('ex-pf-chart').innerHTML = chart(series, 'distance along the line (' + unit + ')', labelOf(st.comp) + (unitOf(st.comp) ? ' (' + unitOf(st.comp) + ')' : '')) +
      '<div class="ex-dim">' + esc(frameName(st.frame)) + (sig ? '; shaded: ±2σ, the band-averaged σ of the points (not reduced by the averaging: neighbouring points share pixels)' : '') +
      feNote + '.</div>';
    // the CSV of `dicurve profile` (output/profile_csv.rs): distance_px 3 decimals,
    // distance_mm 5 (with a scale), the value 8 decimals or NaN
    let csv = SCALE ? 'distance_px,distance_mm,value\n' : 'distance_px,value\n';
    for (const [d, v] of prof) csv += d.toFixed(3) + (SCALE ? ',' + (d / SCALE).toFixed(5) : '') + ',' + (Number.isFinite(v) ? v.toFixed(8) : 'NaN') + '\n';
    $('ex-pf-csv').value = csv;
    const dir = D.frames[st.frame].file.replace(/^.*\//, '').replace(/\.[^.]*$/, '');
    $('ex-pf-cmd').textContent = PROFILE_CLI[st.comp]
      ? 'dicurve profile OUT/front/' + dir + '/field.csv --from ' + pf.from.join(',') + ' --to ' + pf.to.join(',') + ' --width ' + pf.width + ' --component ' + PROFILE_CLI[st.comp] + (SCALE ? ' --px-per-mm ' + SCALE : '')
      : '(dicurve profile does not follow ' + labelOf(st.comp) + ')';
    $('ex-pf-from').value = pf.from.join(','); $('ex-pf-to').value = pf.to.join(','); $('ex-pf-width').value = pf.width;
  }

  function roiPanel() {
    $('ex-roi-toml').value = roiToml();
    const out = outsidePoints();
    const o = $('ex-roi-count');
    o.textContent = st.shapes.length ? out.length + ' of ' + N + ' grid points outside-mask' : '';
    o.dataset.outside = JSON.stringify(out.map((p) => gridXY(p)));
  }

  function redraw() {
    drawMap(maps[0], st.frame, st.comp);
    maps[1].fig.hidden = !st.compare;
    if (st.compare) drawMap(maps[1], st.frame2, st.comp2);
    readout();
  }
  function refreshAll() {
    const [lo, hi] = st.comp === 'status' ? ['', ''] : range(st.comp, st.frame);
    $('ex-lo').value = lo === '' ? '' : lo.toPrecision(4);
    $('ex-hi').value = hi === '' ? '' : hi.toPrecision(4);
    $('ex-frame-label').textContent = frameName(st.frame);
    $('ex-frame').value = st.frame;
    redraw(); probesPanel(); profilePanel(); roiPanel();
  }

  // ---- interaction ---------------------------------------------------------------------------
  function setFrame(fi) {
    st.frame = Math.max(0, Math.min(frames.length - 1, fi));
    refreshAll();
  }
  function zoomAt(f, sx, sy) {
    const [x, y] = toImage(sx, sy);
    st.z = Math.max(1, Math.min(64, st.z * f));
    st.vx = x + 0.5 - sx / k(); st.vy = y + 0.5 - sy / k();
    clampView(); redraw();
  }
  function clampView() {
    const vw = W / st.z, vh = H / st.z;
    st.vx = Math.max(0, Math.min(W - vw, st.vx)); st.vy = Math.max(0, Math.min(H - vh, st.vy));
  }
  const pos = (e) => {
    const r = e.target.getBoundingClientRect();
    return [e.clientX - r.left - e.target.clientLeft, e.clientY - r.top - e.target.clientTop];
  };
  function finishPolygon() {
    // a double-click's two clicks leave the same corner twice: keep one
    const pts = st.poly ? st.poly.points.filter((q, i, a) => !i || q[0] !== a[i - 1][0] || q[1] !== a[i - 1][1]) : [];
    if (pts.length >= 3) st.shapes.push({ shape: 'polygon', mode: $('ex-roi-mode').value, points: pts });
    st.poly = null;
    roiPanel(); redraw();
  }
  function onDown(e) {
    const [sx, sy] = pos(e), [x, y] = toImage(sx, sy);
    e.target.focus();
    const tool = e.button === 1 ? 'pan' : st.tool;
    st.drag = { tool, sx, sy, x, y, vx: st.vx, vy: st.vy, moved: false };
    e.preventDefault();
  }
  function onMove(e) {
    const [sx, sy] = pos(e), [x, y] = toImage(sx, sy);
    const d = st.drag;
    if (d) {
      if (Math.hypot(sx - d.sx, sy - d.sy) > 3) d.moved = true;
      if (d.tool === 'pan') { st.vx = d.vx - (sx - d.sx) / k(); st.vy = d.vy - (sy - d.sy) / k(); clampView(); }
      if (d.tool === 'profile' && d.moved) d.line = { from: [r1(d.x), r1(d.y)], to: [r1(x), r1(y)], width: +$('ex-pf-width').value || 0 };
      const m = $('ex-roi-mode').value;
      if (d.tool === 'rect' && d.moved) d.shape = { shape: 'rectangle', mode: m, rect: [r1(Math.min(d.x, x)), r1(Math.min(d.y, y)), r1(Math.max(d.x, x)), r1(Math.max(d.y, y))] };
      if (d.tool === 'circle' && d.moved) d.shape = { shape: 'circle', mode: m, centre: [r1(d.x), r1(d.y)], radius: r1(Math.hypot(x - d.x, y - d.y)) };
    }
    if (st.poly) st.poly.hover = [r1(x), r1(y)];
    st.cursor = nearestPoint(x, y);
    redraw();
  }
  function onUp(e) {
    const d = st.drag;
    st.drag = null;
    if (!d) return;
    const [sx, sy] = pos(e), [x, y] = toImage(sx, sy);
    if (d.tool === 'probe' && !d.moved) pin(nearestPoint(x, y));
    if (d.tool === 'profile' && d.line) { st.profile = d.line; profilePanel(); }
    if ((d.tool === 'rect' || d.tool === 'circle') && d.shape) {
      const s = d.shape;
      if ((s.rect && s.rect[2] > s.rect[0] && s.rect[3] > s.rect[1]) || s.radius > 0) st.shapes.push(s);
      roiPanel();
    }
    if (d.tool === 'polygon' && !d.moved) {
      const q = [r1(x), r1(y)];
      if (!st.poly) st.poly = { points: [] };
      const first = st.poly.points[0];
      if (first && st.poly.points.length >= 3 && Math.hypot(...toScreen(...first).map((v, i) => v - [sx, sy][i])) < 6) finishPolygon();
      else st.poly.points.push(q);
    }
    redraw();
  }
  function pin(p) {
    if (p < 0) return;
    const i = st.probes.indexOf(p);
    if (i >= 0) st.probes.splice(i, 1); else st.probes.push(p);
    probesPanel(); redraw();
  }
  function onKey(e) {
    const mv = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] }[e.key];
    if (mv) {
      let p = st.cursor;
      if (p < 0) p = Math.floor(NY / 2) * NX + Math.floor(NX / 2);
      else {
        const i = Math.max(0, Math.min(NX - 1, (p % NX) + mv[0])), j = Math.max(0, Math.min(NY - 1, Math.floor(p / NX) + mv[1]));
        p = j * NX + i;
      }
      st.cursor = p; redraw();
    } else if (e.key === 'Enter' || e.key === ' ') {
      if (st.poly) finishPolygon(); else pin(st.cursor);
    } else if (e.key === 'Escape') { st.poly = null; redraw(); }
    else if (e.key === 'PageUp') setFrame(st.frame - 1);
    else if (e.key === 'PageDown') setFrame(st.frame + 1);
    else if (e.key === '+' || e.key === '=') zoomAt(1.5, CW / 2, CH / 2);
    else if (e.key === '-') zoomAt(1 / 1.5, CW / 2, CH / 2);
    else if (e.key === '0') { st.z = 1; st.vx = 0; st.vy = 0; redraw(); } else return;
    e.preventDefault();
  }

  function wire() {
    const opts = (sel, items, value) => {
      sel.innerHTML = items.map(([v, t]) => '<option value="' + esc(v) + '">' + esc(t) + '</option>').join('');
      sel.value = value;
    };
    const compItems = CHOICES.map((c) => [c, labelOf(c) + (unitOf(c) ? ' (' + unitOf(c) + ')' : '')]);
    opts($('ex-comp'), compItems, st.comp);
    opts($('ex-comp2'), compItems, st.comp2);
    opts($('ex-frame2'), D.frames.map((f, i) => [String(i), frameName(i)]), String(st.frame2));
    $('ex-frame').max = String(frames.length - 1);
    $('ex-frame').addEventListener('input', (e) => setFrame(+e.target.value));
    $('ex-comp').addEventListener('change', (e) => { st.comp = e.target.value; refreshAll(); });
    $('ex-comp2').addEventListener('change', (e) => { st.comp2 = e.target.value; redraw(); });
    $('ex-frame2').addEventListener('change', (e) => { st.frame2 = +e.target.value; redraw(); });
    $('ex-compare').addEventListener('change', (e) => {
      st.compare = e.target.checked;
      $('ex-frame2').disabled = $('ex-comp2').disabled = !st.compare;
      redraw();
    });
    $('ex-smooth').addEventListener('change', (e) => { st.smooth = e.target.checked; redraw(); });
    $('ex-ref').addEventListener('input', (e) => { st.mapAlpha = +e.target.value / 100; redraw(); });
    $('ex-fixed').addEventListener('change', (e) => { st.fixed = e.target.checked; refreshAll(); });
    const custom = () => {
      const lo = parseFloat($('ex-lo').value), hi = parseFloat($('ex-hi').value);
      if (Number.isFinite(lo) && Number.isFinite(hi) && hi > lo && st.comp !== 'status') { st.custom[st.comp] = [lo, hi]; refreshAll(); }
    };
    $('ex-lo').addEventListener('change', custom);
    $('ex-hi').addEventListener('change', custom);
    $('ex-reset').addEventListener('click', () => { delete st.custom[st.comp]; st.fixed = true; $('ex-fixed').checked = true; refreshAll(); });
    document.querySelectorAll('input[name=ex-tool]').forEach((r) => r.addEventListener('change', (e) => {
      st.tool = e.target.value;
      if (st.tool !== 'polygon') st.poly = null;
      redraw();
    }));
    $('ex-zoom-in').addEventListener('click', () => zoomAt(1.5, CW / 2, CH / 2));
    $('ex-zoom-out').addEventListener('click', () => zoomAt(1 / 1.5, CW / 2, CH / 2));
    $('ex-zoom-reset').addEventListener('click', () => { st.z = 1; st.vx = 0; st.vy = 0; redraw(); });
    $('ex-probes-clear').addEventListener('click', () => { st.probes = []; probesPanel(); redraw(); });
    $('ex-pf-go').addEventListener('click', () => {
      const pair = (s) => s.split(',').map(Number);
      const from = pair($('ex-pf-from').value), to = pair($('ex-pf-to').value), width = Math.max(0, +$('ex-pf-width').value || 0);
      if (from.length === 2 && to.length === 2 && from.concat(to).every(Number.isFinite)) { st.profile = { from, to, width }; profilePanel(); redraw(); }
    });
    $('ex-pf-lines').innerHTML = (D.lines || []).map((l, i) => '<button type="button" data-line="' + i + '">along “' + esc(l.name) + '”' + (l.fe.length ? ' (FE)' : '') + '</button>').join(' ');
    $('ex-pf-lines').addEventListener('click', (e) => {
      const i = e.target.dataset ? e.target.dataset.line : undefined;
      if (i === undefined) return;
      const l = D.lines[+i];
      st.profile = { from: l.from.slice(), to: l.to.slice(), width: l.width };
      profilePanel(); redraw();
    });
    $('ex-pf-width').addEventListener('change', () => { if (st.profile) { st.profile.width = Math.max(0, +$('ex-pf-width').value || 0); profilePanel(); redraw(); } });
    $('ex-roi-undo').addEventListener('click', () => { st.shapes.pop(); roiPanel(); redraw(); });
    $('ex-roi-clear').addEventListener('click', () => { st.shapes = []; st.poly = null; roiPanel(); redraw(); });
    $('ex-roi-copy').addEventListener('click', () => {
      const t = $('ex-roi-toml');
      t.select();
      const done = () => { $('ex-roi-count').textContent += ' (copied)'; };
      if (navigator.clipboard && navigator.clipboard.writeText) navigator.clipboard.writeText(t.value).then(done, () => { try { document.execCommand('copy'); done(); } catch (err) { /* selected for the user to copy */ } });
      else { try { document.execCommand('copy'); done(); } catch (err) { /* selected */ } }
    });
    for (const m of maps) {
      const c = m.canvas;
      c.width = CW; c.height = CH;
      // pointer events: fractional positions, and a drag keeps its map when it leaves it
      c.addEventListener('pointerdown', (e) => { c.setPointerCapture(e.pointerId); onDown(e); });
      c.addEventListener('pointermove', onMove);
      c.addEventListener('pointerup', onUp);
      c.addEventListener('pointerleave', () => { if (st.drag) return; st.cursor = -1; if (st.poly) st.poly.hover = null; redraw(); });
      c.addEventListener('dblclick', (e) => { if (st.tool === 'polygon') { e.preventDefault(); finishPolygon(); } });
      c.addEventListener('wheel', (e) => { e.preventDefault(); const [sx, sy] = pos(e); zoomAt(e.deltaY < 0 ? 1.25 : 0.8, sx, sy); }, { passive: false });
      c.addEventListener('keydown', onKey);
      c.addEventListener('auxclick', (e) => e.preventDefault());
    }
  }

  // for the browser tests and the curious: where grid point (i, j) is on screen
  function gridToClient(i, j, which) {
    const c = maps[which || 0].canvas, r = c.getBoundingClientRect();
    const [sx, sy] = toScreen(X0 + i * STEP, Y0 + j * STEP);
    return { x: r.left + c.clientLeft + sx, y: r.top + c.clientTop + sy };
  }

  async function start() {
    frames = await Promise.all(D.frames.map(decode));
    if (D.reference) {
      await new Promise((ok) => { refImg.onload = ok; refImg.onerror = ok; refImg.src = D.reference; });
    }
    st.frame2 = Math.max(0, frames.length - 2);
    wire();
    $('ex-controls').hidden = false; $('ex-tools').hidden = false;
    $('ex-status').textContent = '';
    $('ex-status').hidden = true;
    refreshAll();
  }
  const ready = start();
  window.dicurveExplore = { ready, gridToClient, state: st, grid: D.grid, frames: D.frames, outsidePoints, boundAt };
  ready.catch((e) => { $('ex-status').textContent = 'The interactive maps could not start: ' + e.message; });
})();
