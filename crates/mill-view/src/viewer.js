// gastric-mill's 3-D view: a canvas renderer written for this scene (five
// rigid pieces, ten paths, three cusps), no library. The data are in the
// page (#gm-data): per run, frame times (f64) and per frame the world 3x4
// transform of P1..P5 (origin, rotation row by row), the ten path tensions
// and the seven activations (f32), computed by the model's own kinematics.
// A pose between two frames is the linear blend of the two transforms, so a
// point shown at t is the linear interpolation of the point at the two
// frames around t: trajectory.csv interpolated between its rows.
// Typed arrays read the bytes in the machine's order: little-endian on
// every platform a browser runs on today.
(function () {
  'use strict';
  const DATA = JSON.parse(document.getElementById('gm-data').textContent);
  const DEG = Math.PI / 180;
  const NEURONS = ['GM', 'DG', 'LG', 'MG', 'LPG', 'AM', 'Int1'];
  const VIEWS = {
    dorsal: { az: 90 * DEG, el: 90 * DEG },
    lateral: { az: 0, el: 0 },
    frontal: { az: -90 * DEG, el: 0 },
    oblique: { az: -75 * DEG, el: 35 * DEG },
  };
  const BONE = [200, 180, 140];
  // The seed's P1-P5 and the ossicles they stand for (Maynard & Dando 1974;
  // the seed's Figure 4).
  const OSSICLES = { P1: 'P1 (I, II)', P2: 'P2 (VII)', P3: 'P3 (VI)', P4: 'P4 (III-V)', P5: 'P5 (XIV)' };
  const MEDIAL = [15, 15, 15], LATERAL = [110, 45, 140];
  const TRAIL_S = 1.5;

  function decode(b64, Type) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const mirror = (p) => [-p[0], p[1], p[2]];
  const mid = (a, b) => [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2];
  const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
  const clamp01 = (x) => (x < 0 ? 0 : x > 1 ? 1 : x);
  const mix = (c0, c1, w) => [0, 1, 2].map((k) => Math.round(c0[k] + (c1[k] - c0[k]) * w));
  const rgb = (c, a) => (a === undefined ? `rgb(${c[0]},${c[1]},${c[2]})` : `rgba(${c[0]},${c[1]},${c[2]},${a})`);
  const shade = (c, s) => c.map((v) => Math.round(Math.min(255, v * s)));
  // Screen distance from point q to the segment a-c (px).
  const segDist = (q, a, c) => {
    const dx = c[0] - a[0], dy = c[1] - a[1], L = dx * dx + dy * dy;
    const u = L > 0 ? clamp01(((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / L) : 0;
    return Math.hypot(q[0] - a[0] - u * dx, q[1] - a[1] - u * dy);
  };
  // Whether point q lies inside the screen polygon sp (even-odd rule).
  const inside = (q, sp) => {
    let c = false;
    for (let i = 0, j = sp.length - 1; i < sp.length; j = i++) {
      const a = sp[i], b = sp[j];
      if ((a[1] > q[1]) !== (b[1] > q[1]) && q[0] < ((b[0] - a[0]) * (q[1] - a[1])) / (b[1] - a[1]) + a[0]) c = !c;
    }
    return c;
  };

  // One run: its frames, the pose at any time, its cusps and traces.
  class Run {
    constructor(d) {
      this.d = d;
      this.name = d.name;
      this.t = decode(d.t, Float64Array);
      this.v = decode(d.data, Float32Array);
      this.P = d.per_frame;
      this.n = d.frames;
      if (this.t.length !== this.n || this.v.length !== this.n * this.P) {
        throw new Error(`${d.name}: the page's data are truncated`);
      }
      this.t0 = this.t[0];
      this.t1 = this.t[this.n - 1];
      this.state = new Float64Array(this.P);
      const nm = d.muscles.length;
      this.actMax = 0;
      for (let i = 0; i < this.n; i++) {
        for (let m = 0; m < nm; m++) this.actMax = Math.max(this.actMax, this.v[i * this.P + this.P - nm + m]);
      }
      this.trace = { my: new Float64Array(this.n), mz: new Float64Array(this.n), gap: new Float64Array(this.n) };
      const s = new Float64Array(this.P);
      // The cusps over the run (every few frames), for the teeth's inset.
      this.teeth = [];
      for (let i = 0; i < this.n; i++) {
        for (let k = 0; k < this.P; k++) s[k] = this.v[i * this.P + k];
        const c = this.cuspsOf(s);
        this.trace.my[i] = c.medial[1];
        this.trace.mz[i] = c.medial[2];
        this.trace.gap[i] = 2 * c.left[0];
        if (i % Math.max(1, Math.floor(this.n / 400)) === 0) this.teeth.push(c.medial, c.left, c.right);
      }
      this.shown = this.t0;
    }
    // Frame index i and weight w with t between frames i and i + 1.
    locate(t) {
      const T = this.t;
      if (!(t > T[0])) return [0, 0];
      if (t >= this.t1) return [this.n - 1, 0];
      let lo = 0, hi = this.n - 1;
      while (hi - lo > 1) {
        const m = (lo + hi) >> 1;
        if (T[m] <= t) lo = m; else hi = m;
      }
      return [lo, (t - T[lo]) / (T[lo + 1] - T[lo])];
    }
    // The interpolated state at t, into out.
    stateAt(t, out) {
      const [i, w] = this.locate(t);
      const a = i * this.P, v = this.v;
      if (w === 0) {
        for (let k = 0; k < this.P; k++) out[k] = v[a + k];
      } else {
        const b = a + this.P;
        for (let k = 0; k < this.P; k++) out[k] = v[a + k] + (v[b + k] - v[a + k]) * w;
      }
      return out;
    }
    // World position of point p of body b (0: carapace) in state s.
    point(s, b, p) {
      if (b === 0) return [p[0], p[1], p[2]];
      const o = (b - 1) * 12;
      return [
        s[o] + s[o + 3] * p[0] + s[o + 4] * p[1] + s[o + 5] * p[2],
        s[o + 1] + s[o + 6] * p[0] + s[o + 7] * p[1] + s[o + 8] * p[2],
        s[o + 2] + s[o + 9] * p[0] + s[o + 10] * p[1] + s[o + 11] * p[2],
      ];
    }
    origin(s, b) {
      const o = (b - 1) * 12;
      return [s[o], s[o + 1], s[o + 2]];
    }
    cuspsOf(s) {
      const m = this.d.cusp_medial, l = this.d.cusp_lateral;
      const left = this.point(s, l[0], l[1]);
      return { medial: this.point(s, m[0], m[1]), left, right: mirror(left) };
    }
    cuspsAt(t) {
      return this.cuspsOf(this.stateAt(t, new Float64Array(this.P)));
    }
    tension(s, k) { return s[60 + k]; }
    activation(s, m) { return s[60 + this.d.paths.length + m]; }
    cycleAt(t) {
      const c = this.d.cycles;
      for (let i = 0; i < c.length; i++) if (t >= c[i].start && t < c[i].end) return [i, c[i]];
      return [-1, null];
    }
    // Every point drawn at a few frames (for the camera's extent and framing).
    extent(box) {
      const s = new Float64Array(this.P);
      const every = Math.max(1, Math.floor(this.n / 60));
      for (let i = 0; i < this.n; i += every) {
        for (let k = 0; k < this.P; k++) s[k] = this.v[i * this.P + k];
        this.d.bodies.forEach((body, j) => body.outline.forEach((p) => {
          const w = this.point(s, j + 1, p);
          box.add(w); box.add(mirror(w));
        }));
        this.d.paths.forEach((p) => {
          [p.from, p.to].forEach((e) => { const w = this.point(s, e[0], e[1]); box.add(w); box.add(mirror(w)); });
        });
        const c = this.cuspsOf(s);
        [c.medial, c.left, c.right].forEach((w) => box.add(w));
      }
    }
  }

  const runs = DATA.runs.map((d) => new Run(d));
  const T0 = Math.min(...runs.map((r) => r.t0));
  const T1 = Math.max(...runs.map((r) => r.t1));
  const dtFrame = runs[0].n > 1 ? (runs[0].t1 - runs[0].t0) / (runs[0].n - 1) : 0.01;

  // The scene's extent, shared by every run (one scale for a comparison).
  // Its points are kept too, for the framing that fits them to the canvas.
  const cloud = [];
  const box = {
    lo: [Infinity, Infinity, Infinity], hi: [-Infinity, -Infinity, -Infinity],
    add(p) {
      cloud.push(p);
      for (let k = 0; k < 3; k++) { this.lo[k] = Math.min(this.lo[k], p[k]); this.hi[k] = Math.max(this.hi[k], p[k]); }
    },
  };
  runs.forEach((r) => r.extent(box));
  const target = mid(box.lo, box.hi);
  const radius = Math.max(1, 0.5 * dist(box.lo, box.hi));
  // One colour scale for every run of the page, so that a pair compares.
  const MAX_TENSION = Math.max(1e-9, ...runs.map((r) => r.d.max_tension));
  const ACT_MAX = Math.max(1e-9, ...runs.map((r) => r.actMax));

  const ui = {
    t: T0, playing: false, speed: 1, colour: 'activation', trails: true, persp: false, loop: true,
    inset: true, labels: { muscles: false, ossicles: false, teeth: false },
    cam: { az: VIEWS.frontal.az, el: VIEWS.frontal.el, zoom: 1 }, dirty: true,
  };

  function basis(cam) {
    const ce = Math.cos(cam.el), se = Math.sin(cam.el), ca = Math.cos(cam.az), sa = Math.sin(cam.az);
    const f = [-ce * ca, -ce * sa, -se];
    const r = [-sa, ca, 0];
    return { r, u: cross(r, f), f };
  }

  // The mill's extent on the screen plane of a camera basis: its centre
  // and half-widths (mm), from every point it takes over the run.
  const framings = new Map();
  function framing(B, points = cloud, id = 'mill') {
    const key = `${id}:${B.f[0].toFixed(4)},${B.f[1].toFixed(4)},${B.f[2].toFixed(4)}`;
    if (!framings.has(key)) {
      let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
      for (const w of points) {
        const q = sub(w, target), x = dot(q, B.r), y = dot(q, B.u);
        x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      }
      if (framings.size > 500) framings.clear();
      framings.set(key, { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, hw: Math.max(0.5, (x1 - x0) / 2), hh: Math.max(0.5, (y1 - y0) / 2) });
    }
    return framings.get(key);
  }

  // A projection with scale s (px per mm) that puts the screen-plane point
  // (cx, cy) of the camera basis B at pixel (ox, oy).
  function projection(B, s, ox, oy, cx, cy) {
    const D = 3.5 * radius;
    return {
      B, s, persp: ui.persp,
      p(w) {
        const q = sub(w, target);
        const x = dot(q, B.r) - cx, y = dot(q, B.u) - cy, z = dot(q, B.f);
        const k = ui.persp ? (s * D) / (D + z) : s;
        return [ox + x * k, oy - y * k, z, k];
      },
    };
  }

  // The projection onto a canvas of W x H px that fits the whole mill,
  // over the whole run, between the text at the top (`top` px) and the
  // scale bar at the bottom (`bottom` px); the wheel's zoom scales it.
  function projector(W, H, top, bottom) {
    const B = basis(ui.cam);
    const f = framing(B);
    const h = Math.max(16, H - top - bottom);
    const s = ui.cam.zoom * 0.95 * Math.min(W / (2 * f.hw), h / (2 * f.hh));
    return projection(B, s, W / 2, top + h / 2, f.cx, f.cy);
  }

  // The primitives of one run at state s, drawn far to near.
  function scene(run, s, pr, t) {
    const prims = [];
    const d = run.d;
    const fog = (z) => 1.08 - 0.28 * clamp01((z + radius) / (2 * radius));
    d.bodies.forEach((body, j) => {
      const b = j + 1;
      const medial = b <= 3;
      const world = body.outline.map((p) => run.point(s, b, p));
      const copies = [world];
      if (!medial || body.outline.some((p) => Math.abs(p[0]) > 1e-9)) copies.push(world.map(mirror));
      copies.forEach((pts) => {
        const sp = pts.map((w) => pr.p(w));
        if (body.closed) {
          const z = sp.reduce((a, q) => a + q[2], 0) / sp.length;
          // Newell's normal, for the plate's shading.
          let n = [0, 0, 0];
          for (let i = 0; i + 1 < pts.length; i++) {
            const a = pts[i], c = pts[i + 1];
            n = [n[0] + (a[1] - c[1]) * (a[2] + c[2]), n[1] + (a[2] - c[2]) * (a[0] + c[0]), n[2] + (a[0] - c[0]) * (a[1] + c[1])];
          }
          const nl = Math.hypot(n[0], n[1], n[2]) || 1;
          const lit = 0.7 + 0.35 * Math.abs(dot(n, pr.B.f) / nl);
          prims.push({ z, name: body.name, hit: (q) => inside(q, sp), draw(ctx) {
            ctx.beginPath();
            sp.forEach((q, i) => (i ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1])));
            ctx.closePath();
            ctx.fillStyle = rgb(shade(BONE, lit * fog(z)), 0.88);
            ctx.fill();
          } });
        }
        for (let i = 0; i + 1 < sp.length; i++) {
          const a = sp[i], c = sp[i + 1];
          const z = (a[2] + c[2]) / 2;
          const w = 0.55 * a[3];
          prims.push({ z: z - 1e-3, name: body.name, hit: (q, r) => segDist(q, a, c) < r + Math.max(2, w) / 2,
            draw(ctx) { tube(ctx, a, c, w, BONE, fog(z)); } });
        }
      });
      if (b >= 2) {
        // The joint at this body's origin (P1-P2, P2-P3, P3-P4, P4-P5).
        const o = run.origin(s, b);
        const js = b <= 3 ? [o] : [o, mirror(o)];
        js.forEach((w) => { const q = pr.p(w); prims.push({ z: q[2] - 2e-3, draw(ctx) { ball(ctx, q, 0.42 * q[3], [90, 90, 90]); } }); });
      }
    });
    d.paths.forEach((path, k) => {
      const a = run.point(s, path.from[0], path.from[1]);
      const c = run.point(s, path.to[0], path.to[1]);
      const ends = path.paired ? [[a, c], [mirror(a), mirror(c)]] : [[a, c]];
      let colour;
      if (ui.colour === 'force') {
        const w = clamp01(run.tension(s, k) / MAX_TENSION);
        colour = path.muscle ? mix([246, 221, 216], [150, 20, 20], w) : mix([214, 234, 248], [21, 67, 96], w);
      } else if (path.muscle) {
        const m = d.muscles.indexOf(path.name);
        const w = clamp01(run.activation(s, m) / ACT_MAX);
        colour = mix([240, 200, 195], [160, 16, 16], w);
      } else {
        colour = [93, 138, 168];
      }
      ends.forEach(([p, q]) => {
        const sp = pr.p(p), sq = pr.p(q);
        const z = (sp[2] + sq[2]) / 2;
        const lw = Math.max(1.5, (path.muscle ? 0.5 : 0.28) * sp[3]);
        prims.push({ z, name: path.name, hit: (c, r) => segDist(c, sp, sq) < r + lw / 2, draw(ctx) {
          ctx.strokeStyle = rgb(colour);
          ctx.lineWidth = lw;
          ctx.setLineDash(path.muscle ? [] : [0.6 * sp[3], 0.4 * sp[3]]);
          ctx.lineCap = 'round';
          ctx.beginPath(); ctx.moveTo(sp[0], sp[1]); ctx.lineTo(sq[0], sq[1]); ctx.stroke();
          ctx.setLineDash([]);
        } });
      });
      [path.from, path.to].forEach((e) => {
        if (e[0] !== 0) return;
        [e[1], mirror(e[1])].forEach((w) => {
          const q = pr.p(w);
          prims.push({ z: q[2], draw(ctx) {
            const h = Math.max(2, 0.3 * q[3]);
            ctx.fillStyle = '#555'; ctx.fillRect(q[0] - h, q[1] - h, 2 * h, 2 * h);
          } });
        });
      });
    });
    const cusps = run.cuspsOf(s);
    if (d.food_diameter) {
      [cusps.left, cusps.right].forEach((l) => {
        const gap = dist(cusps.medial, l);
        const q = pr.p(mid(cusps.medial, l));
        const squeezed = gap < d.food_diameter;
        prims.push({ z: q[2], draw(ctx) {
          ball(ctx, q, 0.5 * Math.min(gap, d.food_diameter) * q[3], squeezed ? [214, 120, 60] : [235, 160, 100], 0.85);
        } });
      });
    }
    if (ui.trails) {
      const step = Math.max(dtFrame, 0.02);
      const keys = [['medial', [20, 20, 20]], ['left', [125, 60, 152]], ['right', [125, 60, 152]]];
      let prev = null;
      for (let tt = t - TRAIL_S; tt <= t + 1e-9; tt += step) {
        if (tt < run.t0) continue;
        const c = run.cuspsAt(Math.min(tt, t));
        const sc = keys.map(([k]) => pr.p(c[k]));
        if (prev) {
          const age = clamp01((t - tt) / TRAIL_S);
          keys.forEach(([, col], i) => {
            const a = prev[i], b = sc[i];
            prims.push({ z: (a[2] + b[2]) / 2, draw(ctx) {
              ctx.strokeStyle = rgb(col, 0.75 * (1 - age));
              ctx.lineWidth = Math.max(1.2, 0.18 * b[3]);
              ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
            } });
          });
        }
        prev = sc;
      }
    }
    [[cusps.medial, MEDIAL, 'medial'], [cusps.left, LATERAL, 'left'], [cusps.right, LATERAL, 'right']].forEach(([w, col, tag]) => {
      const q = pr.p(w);
      prims.push({ z: q[2] - 0.05, tag, q, r: Math.max(2, 0.45 * q[3]), draw(ctx) { ball(ctx, q, 0.45 * q[3], col); } });
    });
    prims.sort((a, b) => b.z - a.z);
    return prims;
  }

  // A rod from a to c: a dark body and a light ridge, for a solid look.
  function tube(ctx, a, c, w, col, lit) {
    ctx.lineCap = 'round';
    ctx.strokeStyle = rgb(shade(col, 0.62 * lit));
    ctx.lineWidth = Math.max(2, w);
    ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(c[0], c[1]); ctx.stroke();
    ctx.strokeStyle = rgb(shade(col, 1.12 * lit));
    ctx.lineWidth = Math.max(1, 0.45 * w);
    const o = -0.15 * w;
    ctx.beginPath(); ctx.moveTo(a[0] + o, a[1] + o); ctx.lineTo(c[0] + o, c[1] + o); ctx.stroke();
  }

  function ball(ctx, q, r, col, alpha) {
    r = Math.max(2, r);
    const g = ctx.createRadialGradient(q[0] - 0.35 * r, q[1] - 0.35 * r, 0.1 * r, q[0], q[1], r);
    g.addColorStop(0, rgb(shade(col, 1.9), alpha));
    g.addColorStop(1, rgb(col, alpha));
    ctx.fillStyle = g;
    ctx.beginPath(); ctx.arc(q[0], q[1], r, 0, 2 * Math.PI); ctx.fill();
  }

  // The font of a scene of W x H px: large enough to read on a projector
  // at a talk's sizes (1/30 of the shorter side), never below 12 px.
  const sceneFont = (W, H, dpr) => Math.max(12 * dpr, Math.round(Math.min(W, H) / 30));
  // The bands of a scene the legends (top) and the scale bar (bottom) take,
  // px, at its font: the framing fits the mill between them.
  const margins = (font) => [8 + 4.9 * font, 2.4 * font];

  // The labels switched on, drawn over the scene: muscles and tissues at
  // their middles, ossicles at their centres, the teeth beside them.
  function drawLabels(run, ctx, s, pr, font) {
    ctx.font = `${Math.round(0.85 * font)}px sans-serif`;
    ctx.textBaseline = 'middle';
    // Greedy placement: each label at the first of its candidate points
    // (along its path, around its centre) where it overlaps no label
    // placed before; at its first candidate when none is free.
    const placed = [];
    const overlap = (a, b) => a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
    const put = (candidates, label, colour, align = 'center') => {
      const w = ctx.measureText(label).width, h = 0.9 * font;
      const boxOf = (q) => {
        const x0 = align === 'center' ? q[0] - w / 2 : align === 'right' ? q[0] - w : q[0];
        return [x0 - 2, q[1] - h / 2, x0 + w + 2, q[1] + h / 2];
      };
      const qs = candidates.map((c) => (c.length === 2 ? c : pr.p(c)));
      const q = qs.find((c) => !placed.some((b) => overlap(boxOf(c), b))) || qs[0];
      placed.push(boxOf(q));
      ctx.textAlign = align;
      ctx.lineWidth = 3; ctx.strokeStyle = 'rgba(255,255,255,0.85)'; ctx.strokeText(label, q[0], q[1]);
      ctx.fillStyle = colour; ctx.fillText(label, q[0], q[1]);
    };
    if (ui.labels.teeth) {
      // Beside each tooth, on the outer side, the medial one below.
      const c = run.cuspsOf(s);
      const m = pr.p(c.medial);
      put([[m[0], m[1] + 0.6 * m[3] + 0.7 * font]], 'medial', 'rgb(15,15,15)');
      [[c.left, 'lateral (left)'], [c.right, 'lateral (right)']].forEach(([w, label]) => {
        const q = pr.p(w), out = q[0] >= m[0] ? 1 : -1;
        put([[q[0] + out * (0.6 * q[3] + 4), q[1]]], label, rgb(LATERAL), out > 0 ? 'left' : 'right');
      });
    }
    if (ui.labels.ossicles) {
      run.d.bodies.forEach((body, j) => {
        const pts = body.outline.map((p) => run.point(s, j + 1, p));
        const c = pts.reduce((a, p) => [a[0] + p[0] / pts.length, a[1] + p[1] / pts.length, a[2] + p[2] / pts.length], [0, 0, 0]);
        put([c, pts[0], pts[pts.length - 1]], OSSICLES[body.name] || body.name, '#6e5a2c');
      });
    }
    if (ui.labels.muscles) {
      run.d.paths.forEach((path) => {
        const a = run.point(s, path.from[0], path.from[1]), c = run.point(s, path.to[0], path.to[1]);
        const along = [0.5, 0.35, 0.65, 0.2, 0.8].map((u) => [a[0] + u * (c[0] - a[0]), a[1] + u * (c[1] - a[1]), a[2] + u * (c[2] - a[2])]);
        put(along, path.name, path.muscle ? '#8e1b1b' : '#1f4e6e');
      });
    }
    ctx.textAlign = 'left';
  }

  // The three teeth magnified, in a box at (x, y) of w x h px: the same
  // scene through a camera framed on the cusps' extent over the run.
  function drawInset(run, ctx, s, pr, t, x, y, w, h, font) {
    const f = framing(pr.B, run.teeth, `teeth-${run.name}`);
    const pad = 0.4; // mm around the cusps' extent
    const si = Math.min(w / (2 * (f.hw + pad)), h / (2 * (f.hh + pad)));
    const pi = projection(pr.B, si, x + w / 2, y + h / 2, f.cx, f.cy);
    ctx.save();
    ctx.beginPath(); ctx.rect(x, y, w, h); ctx.clip();
    ctx.fillStyle = '#fdfdfb'; ctx.fillRect(x, y, w, h);
    // The teeth last, over whatever is in front of them: what the inset is for.
    const prims = scene(run, s, pi, t);
    prims.filter((p) => !p.tag).forEach((p) => p.draw(ctx));
    prims.filter((p) => p.tag).forEach((p) => p.draw(ctx));
    ctx.restore();
    ctx.strokeStyle = '#999'; ctx.lineWidth = 1; ctx.setLineDash([]);
    ctx.strokeRect(x + 0.5, y + 0.5, w - 1, h - 1);
    ctx.font = `${Math.round(0.75 * font)}px sans-serif`;
    ctx.textAlign = 'left'; ctx.textBaseline = 'top';
    const label = `teeth \u00d7${(si / pr.s).toFixed(1)}`;
    ctx.fillStyle = 'rgba(255,255,255,0.85)'; ctx.fillRect(x + 1, y + 1, ctx.measureText(label).width + 8, 0.75 * font + 6);
    ctx.fillStyle = '#444';
    ctx.fillText(label, x + 4, y + 3);
  }

  // The scene of one run at time t, with its scale bar, axes, legends,
  // cycle, labels and the teeth's inset.
  function drawScene(run, ctx, W, H, t, font) {
    const s = run.stateAt(t, run.state);
    const [top, bottom] = margins(font);
    const pr = projector(W, H, top, bottom);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, W, H);
    scene(run, s, pr, t).forEach((p) => p.draw(ctx));
    drawLabels(run, ctx, s, pr, font);
    ctx.font = `bold ${font}px sans-serif`;
    ctx.fillStyle = '#222';
    ctx.textBaseline = 'top';
    ctx.textAlign = 'left';
    ctx.fillText(run.name, 8, 6);
    ctx.textAlign = 'right';
    ctx.fillText(`t = ${t.toFixed(3)} s`, W - 8, 6);
    ctx.font = `${Math.round(0.85 * font)}px sans-serif`;
    ctx.textAlign = 'left';
    // Colour legend: one scale for every run of the page.
    const lg = ui.colour === 'force'
      ? [`force 0 \u2013 ${MAX_TENSION.toFixed(0)} mN`, [246, 221, 216], [150, 20, 20]]
      : [`activation 0 \u2013 ${ACT_MAX.toFixed(2)}`, [240, 200, 195], [160, 16, 16]];
    const gy = 8 + 1.4 * font, gw = 4 * font;
    const grad = ctx.createLinearGradient(8, 0, 8 + gw, 0);
    grad.addColorStop(0, rgb(lg[1])); grad.addColorStop(1, rgb(lg[2]));
    ctx.fillStyle = grad; ctx.fillRect(8, gy, gw, 0.7 * font);
    ctx.fillStyle = '#333';
    ctx.fillText(lg[0] + (ui.colour === 'force' ? ' (tissues blue)' : '; tissues blue, dashed') + (runs.length > 1 ? ', all runs' : ''), 14 + gw, gy - 0.1 * font);
    const [ci, cyc] = run.cycleAt(t);
    ctx.fillText(cyc ? `cycle ${ci + 1} of ${run.d.cycles.length} (${cyc.start.toFixed(1)}\u2013${cyc.end.toFixed(1)} s): ${cyc.class}` : 'no cycle', 8, gy + 1.2 * font);
    // The teeth's legend.
    const ty = gy + 2.4 * font + 0.45 * font;
    let tx = 8 + 0.45 * font;
    [[MEDIAL, 'medial tooth'], [LATERAL, 'lateral teeth (left and right)']].forEach(([col, label]) => {
      ball(ctx, [tx, ty], 0.4 * font, col);
      ctx.fillStyle = '#333'; ctx.textBaseline = 'middle';
      ctx.fillText(label, tx + 0.7 * font, ty);
      tx += 0.7 * font + ctx.measureText(label).width + 1.2 * font;
    });
    ctx.textBaseline = 'top';
    if (ui.inset) {
      const iw = Math.round(0.4 * W), ih = Math.round(0.24 * H);
      drawInset(run, ctx, s, pr, t, W - iw - 6, top, iw, ih, font);
    }
    // Scale bar (exact in the orthographic view; at the centre's depth in perspective).
    let L = 1;
    for (const c of [1, 2, 5, 10, 20]) if (c * pr.s <= 0.3 * W) L = c;
    const x0 = 10, y0 = H - 12;
    ctx.strokeStyle = '#000'; ctx.lineWidth = 2; ctx.setLineDash([]);
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + L * pr.s, y0); ctx.stroke();
    ctx.textBaseline = 'bottom';
    ctx.fillStyle = '#000';
    ctx.fillText(`${L} mm${ui.persp ? ' (at the centre)' : ''}`, x0, y0 - 3);
    // Axes.
    const al = 0.07 * Math.min(W, H);
    const ax = W - al - ctx.measureText('x left').width - 14, ay = H - al - 0.8 * font - 8;
    [[[1, 0, 0], 'x left'], [[0, 1, 0], 'y back'], [[0, 0, 1], 'z up']].forEach(([e, label]) => {
      const dx = dot(e, pr.B.r) * al, dy = -dot(e, pr.B.u) * al;
      // An axis along the line of sight has no direction on screen: no label.
      if (Math.hypot(dx, dy) < 0.25 * al) return;
      ctx.strokeStyle = '#666'; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(ax + dx, ay + dy); ctx.stroke();
      ctx.fillStyle = '#444'; ctx.textBaseline = 'middle';
      ctx.textAlign = dx < 0 ? 'right' : 'left';
      ctx.fillText(label, ax + 1.15 * dx + (dx < 0 ? -2 : 2), ay + 1.15 * dy);
    });
    ctx.textAlign = 'left';
    return { s, pr };
  }

  // What covers a tooth (`medial`, `left`, `right`) in run i's scene at
  // time t as the current camera sees it: the names of the nearer
  // primitives drawn over its centre.
  function covering(i, tag, t, W = 800, H = 600) {
    const run = runs[i];
    const s = run.stateAt(t, new Float64Array(run.P));
    const prims = scene(run, s, projector(W, H, ...margins(sceneFont(W, H, 1))), t);
    const k = prims.findIndex((p) => p.tag === tag);
    const tooth = prims[k];
    const r = 0.5 * tooth.r;
    // The tooth is the end of its own ossicle, which does not hide it.
    const own = run.d.bodies[(tag === 'medial' ? run.d.cusp_medial : run.d.cusp_lateral)[0] - 1].name;
    return [...new Set(prims.slice(k + 1).filter((p) => p.hit && p.name !== own && p.hit(tooth.q, r)).map((p) => p.name))];
  }

  // The motor raster and the cusp traces of a run over [T0, T1], drawn once.
  function panelBackground(run, W, H, font) {
    const c = document.createElement('canvas');
    c.width = W; c.height = H;
    const ctx = c.getContext('2d');
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
    const left = 10.5 * font, right = W - 6;
    const X = (t) => left + ((t - T0) / (T1 - T0 || 1)) * (right - left);
    ctx.font = `${Math.round(0.78 * font)}px sans-serif`;
    ctx.textBaseline = 'middle';
    // Raster: one band per neuron type, its cells as rows within it.
    const types = NEURONS.filter((n) => run.d.spikes.some((tr) => tr.neuron === n))
      .concat([...new Set(run.d.spikes.map((tr) => tr.neuron))].filter((n) => !NEURONS.includes(n)));
    const typeH = types.length ? (0.36 * H) / types.length : 0;
    types.forEach((n, i) => {
      const cells = run.d.spikes.filter((tr) => tr.neuron === n);
      const rowH = typeH / cells.length;
      ctx.fillStyle = '#222';
      cells.forEach((tr, j) => {
        const y = i * typeH + j * rowH;
        for (const t of tr.t) ctx.fillRect(Math.round(X(t)), y + 0.15 * rowH, 1, Math.max(1, 0.7 * rowH));
      });
      ctx.fillStyle = '#333';
      ctx.fillText(n, 4, i * typeH + 0.5 * typeH);
    });
    // A network-driven run: each type's rate as a grey band (black: the largest).
    if (!types.length && run.d.rates && run.d.rates.types.length) {
      const R = run.d.rates;
      const h = (0.36 * H) / R.types.length;
      const top = Math.max(1e-9, ...R.types.map(([, v]) => Math.max(...v)));
      R.types.forEach(([n, v], i) => {
        for (let k = 0; k + 1 < R.t.length; k++) {
          const g = Math.round(255 * (1 - clamp01(v[k] / top)));
          if (g > 250) continue;
          ctx.fillStyle = `rgb(${g},${g},${g})`;
          const x0 = X(R.t[k]);
          ctx.fillRect(x0, i * h + 0.1 * h, Math.max(1, X(R.t[k + 1]) - x0), 0.8 * h);
        }
        ctx.fillStyle = '#333';
        ctx.fillText(n, 4, i * h + 0.5 * h);
      });
    }
    const rasterH = types.length || (run.d.rates && run.d.rates.types.length) ? 0.36 * H : 0;
    // Three traces in bands: medial y, medial z, lateral gap.
    const series = [['medial y, mm', run.trace.my], ['medial z, mm', run.trace.mz], ['lateral gap, mm', run.trace.gap]];
    const bandH = (H - rasterH - 4) / 3;
    series.forEach(([label, v], k) => {
      const top = rasterH + 4 + k * bandH;
      let lo = Infinity, hi = -Infinity;
      for (const x of v) { lo = Math.min(lo, x); hi = Math.max(hi, x); }
      if (k === 2) { lo = Math.min(lo, run.d.closed_below); hi = Math.max(hi, run.d.closed_below); }
      const span = hi - lo || 1;
      const Y = (x) => top + bandH - 3 - ((x - lo) / span) * (bandH - 6);
      ctx.fillStyle = '#333';
      ctx.textAlign = 'left';
      ctx.fillText(label, 4, top + 0.5 * bandH);
      // The band's y scale: its top and bottom values, mm, at ticks.
      ctx.fillStyle = '#666'; ctx.strokeStyle = '#999'; ctx.lineWidth = 1;
      ctx.textAlign = 'right';
      // Top value hangs from the band's top, bottom value stands on its
      // bottom: adjacent bands' numbers never overlap.
      [[hi, Y(hi), 'top'], [lo, Y(lo), 'bottom']].forEach(([v, y, base]) => {
        ctx.beginPath(); ctx.moveTo(left - 3, y); ctx.lineTo(left, y); ctx.stroke();
        ctx.textBaseline = base;
        ctx.fillText(v.toFixed(span < 0.5 ? 2 : 1), left - 5, base === 'top' ? top + 1 : top + bandH - 1);
      });
      ctx.textBaseline = 'middle';
      ctx.textAlign = 'left';
      ctx.strokeStyle = '#ddd';
      ctx.beginPath(); ctx.moveTo(left, top + 1); ctx.lineTo(left, top + bandH - 1); ctx.stroke();
      if (k === 2) {
        ctx.strokeStyle = '#bbb'; ctx.setLineDash([4, 3]); ctx.lineWidth = 1;
        ctx.beginPath(); ctx.moveTo(left, Y(run.d.closed_below)); ctx.lineTo(right, Y(run.d.closed_below)); ctx.stroke();
        ctx.setLineDash([]);
      }
      ctx.strokeStyle = ['#1a5276', '#117a65', '#7d3c98'][k]; ctx.lineWidth = 1.2;
      ctx.beginPath();
      const every = Math.max(1, Math.floor(run.n / (2 * (right - left))));
      for (let i = 0; i < run.n; i += every) {
        const x = X(run.t[i]), y = Y(v[i]);
        if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
      }
      ctx.stroke();
    });
    return { canvas: c, X, W, H };
  }

  function drawPanel(run, ctx, bg, t) {
    ctx.drawImage(bg.canvas, 0, 0);
    const [, cyc] = run.cycleAt(t);
    if (cyc) {
      ctx.fillStyle = 'rgba(52, 152, 219, 0.12)';
      ctx.fillRect(bg.X(cyc.start), 0, bg.X(cyc.end) - bg.X(cyc.start), bg.H);
    }
    const x = bg.X(t);
    ctx.strokeStyle = '#c0392b'; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, bg.H); ctx.stroke();
  }

  // ---- the page ----
  const $ = (id) => document.getElementById(id);
  const main = $('gm-runs');
  const views = runs.map((run) => {
    const el = document.createElement('section');
    el.className = 'run';
    el.innerHTML = '<h2></h2><p class="info"></p><canvas class="scene"></canvas><canvas class="panel"></canvas><p class="cycle"></p>';
    el.querySelector('h2').textContent = run.name;
    el.querySelector('.info').textContent = run.d.info;
    main.appendChild(el);
    return { run, el, scene: el.querySelector('canvas.scene'), panel: el.querySelector('canvas.panel'), cycle: el.querySelector('.cycle'), bg: null };
  });

  const stats = { draws: [], intervals: [], last: null };
  function fit(canvas) {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(16, Math.round(canvas.clientWidth * dpr)), h = Math.max(16, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; return true; }
    return false;
  }
  function shownTime(run) { return Math.min(Math.max(ui.t, run.t0), run.t1); }
  function drawAll() {
    const start = performance.now();
    const dpr = window.devicePixelRatio || 1;
    views.forEach((v) => {
      fit(v.scene);
      if (fit(v.panel) || !v.bg) v.bg = panelBackground(v.run, v.panel.width, v.panel.height, Math.max(11 * dpr, Math.round(v.panel.height / 16)));
      const t = shownTime(v.run);
      v.run.shown = t;
      drawScene(v.run, v.scene.getContext('2d'), v.scene.width, v.scene.height, t, sceneFont(v.scene.width, v.scene.height, dpr));
      drawPanel(v.run, v.panel.getContext('2d'), v.bg, t);
      const [ci, cyc] = v.run.cycleAt(t);
      v.cycle.textContent = cyc ? `cycle ${ci + 1} of ${v.run.d.cycles.length}: ${cyc.class}` : 'no cycle at this time';
    });
    $('gm-time').textContent = `t = ${ui.t.toFixed(3)} s`;
    $('gm-scrub').value = String(ui.t);
    $('gm-play').innerHTML = ui.playing ? '&#10074;&#10074; pause' : '&#9654; play';
    return performance.now() - start;
  }

  function setTime(t) { ui.t = Math.min(Math.max(Number(t), T0), T1); ui.dirty = true; }
  function play() { if (ui.t >= T1) ui.t = T0; ui.playing = true; stats.last = null; ui.dirty = true; }
  function pause() { ui.playing = false; ui.dirty = true; }
  function step(dir, big) {
    pause();
    if (big) { setTime(ui.t + dir); return; }
    const T = runs[0].t;
    const [i, w] = runs[0].locate(ui.t);
    const j = dir > 0 ? i + 1 : w > 0 ? i : i - 1;
    setTime(T[Math.min(Math.max(j, 0), runs[0].n - 1)]);
  }
  function setView(name) { const v = VIEWS[name]; if (v) { ui.cam.az = v.az; ui.cam.el = v.el; ui.dirty = true; } }

  function tick(now) {
    if (ui.playing) {
      if (stats.last !== null) {
        const dt = now - stats.last;
        stats.intervals.push(dt);
        ui.t += (dt / 1000) * ui.speed;
        if (ui.t >= T1) { if (ui.loop) ui.t = T0; else { ui.t = T1; ui.playing = false; } }
      }
      stats.last = now;
      ui.dirty = true;
    }
    if (ui.dirty) {
      ui.dirty = false;
      const ms = drawAll();
      if (ui.playing) stats.draws.push(ms);
      if (stats.draws.length > 2000) { stats.draws.splice(0, 1000); stats.intervals.splice(0, 1000); }
    }
    requestAnimationFrame(tick);
  }

  function summary(a) {
    if (!a.length) return { n: 0, mean: null, p95: null, max: null };
    const s = a.slice().sort((x, y) => x - y);
    return { n: a.length, mean: s.reduce((x, y) => x + y, 0) / s.length, p95: s[Math.min(s.length - 1, Math.floor(0.95 * s.length))], max: s[s.length - 1] };
  }

  function wire() {
    const scrub = $('gm-scrub');
    scrub.min = String(T0); scrub.max = String(T1);
    scrub.addEventListener('input', () => { pause(); setTime(scrub.value); drawAll(); ui.dirty = false; });
    $('gm-play').addEventListener('click', () => (ui.playing ? pause() : play()));
    $('gm-back').addEventListener('click', () => step(-1, false));
    $('gm-fwd').addEventListener('click', () => step(1, false));
    $('gm-speed').addEventListener('change', (e) => { ui.speed = Number(e.target.value); });
    $('gm-colour').addEventListener('change', (e) => { ui.colour = e.target.value; ui.dirty = true; });
    $('gm-trails').addEventListener('change', (e) => { ui.trails = e.target.checked; ui.dirty = true; });
    $('gm-persp').addEventListener('change', (e) => { ui.persp = e.target.checked; ui.dirty = true; });
    $('gm-loop').addEventListener('change', (e) => { ui.loop = e.target.checked; });
    $('gm-inset').addEventListener('change', (e) => { ui.inset = e.target.checked; ui.dirty = true; });
    ['muscles', 'ossicles', 'teeth'].forEach((k) => $(`gm-label-${k}`).addEventListener('change', (e) => { ui.labels[k] = e.target.checked; ui.dirty = true; }));
    $('gm-fit').addEventListener('click', () => { ui.cam.zoom = 1; ui.dirty = true; });
    document.querySelectorAll('button').forEach((b) => b.addEventListener('mousedown', (e) => e.preventDefault()));
    document.querySelectorAll('[data-view]').forEach((b) => b.addEventListener('click', () => setView(b.dataset.view)));
    const speeds = [0.25, 0.5, 1, 2, 4, 8];
    const setSpeed = (x) => { ui.speed = x; $('gm-speed').value = String(x); };
    document.addEventListener('keydown', (e) => {
      if (e.target && e.target.tagName === 'SELECT') return;
      const k = e.key;
      let handled = true;
      if (k === ' ') ui.playing ? pause() : play();
      else if (k === 'ArrowRight') step(1, e.shiftKey);
      else if (k === 'ArrowLeft') step(-1, e.shiftKey);
      else if (k === 'Home') { pause(); setTime(T0); }
      else if (k === 'End') { pause(); setTime(T1); }
      else if (k === ']') setSpeed(speeds[Math.min(speeds.length - 1, speeds.indexOf(ui.speed) + 1)]);
      else if (k === '[') setSpeed(speeds[Math.max(0, speeds.indexOf(ui.speed) - 1)]);
      else if (k === '1') setView('dorsal');
      else if (k === '2') setView('lateral');
      else if (k === '3') setView('frontal');
      else if (k === 'c') { ui.colour = ui.colour === 'force' ? 'activation' : 'force'; $('gm-colour').value = ui.colour; ui.dirty = true; }
      else if (k === 'p') { ui.persp = !ui.persp; $('gm-persp').checked = ui.persp; ui.dirty = true; }
      else if (k === 'f') { ui.cam.zoom = 1; ui.dirty = true; }
      else if (k === 'l') {
        const on = !(ui.labels.muscles && ui.labels.ossicles && ui.labels.teeth);
        ['muscles', 'ossicles', 'teeth'].forEach((n) => { ui.labels[n] = on; $(`gm-label-${n}`).checked = on; });
        ui.dirty = true;
      }
      else handled = false;
      if (handled) e.preventDefault();
    });
    views.forEach((v) => {
      let drag = null;
      v.scene.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; v.scene.setPointerCapture(e.pointerId); });
      v.scene.addEventListener('pointerup', () => { drag = null; });
      v.scene.addEventListener('pointermove', (e) => {
        if (!drag) return;
        ui.cam.az -= (e.clientX - drag[0]) * 0.01;
        ui.cam.el = Math.max(-Math.PI / 2, Math.min(Math.PI / 2, ui.cam.el + (e.clientY - drag[1]) * 0.01));
        drag = [e.clientX, e.clientY];
        ui.dirty = true;
      });
      v.scene.addEventListener('wheel', (e) => {
        e.preventDefault();
        ui.cam.zoom = Math.max(0.2, Math.min(8, ui.cam.zoom * Math.exp(-e.deltaY * 0.001)));
        ui.dirty = true;
      }, { passive: false });
    });
    window.addEventListener('resize', () => { ui.dirty = true; });
  }

  // For tests and scripts: the current time and cusp positions, and control.
  window.gastricMill = {
    version: DATA.version,
    runs: runs.map((r) => r.name),
    time: () => ui.t,
    times: () => runs.map((r) => r.shown),
    span: () => [T0, T1],
    setTime: (t) => { pause(); setTime(t); drawAll(); ui.dirty = false; return ui.t; },
    play, pause,
    playing: () => ui.playing,
    setSpeed: (x) => { ui.speed = Number(x); $('gm-speed').value = String(x); },
    speed: () => ui.speed,
    view: setView,
    camera: () => ({ az: ui.cam.az / DEG, el: ui.cam.el / DEG, zoom: ui.cam.zoom }),
    covering: (i, tag, t) => covering(i || 0, tag || 'medial', t === undefined ? runs[i || 0].shown : t),
    setLabels: (o) => { Object.assign(ui.labels, o); ['muscles', 'ossicles', 'teeth'].forEach((n) => { $(`gm-label-${n}`).checked = ui.labels[n]; }); drawAll(); },
    scales: () => ({ maxTension: MAX_TENSION, maxActivation: ACT_MAX }),
    // Where the whole mill (every point over the run) falls in run i's
    // scene canvas, and the band the framing fits it into.
    extentOnScreen: (i) => {
      const c = views[i || 0].scene, font = sceneFont(c.width, c.height, window.devicePixelRatio || 1);
      const [top, bottom] = margins(font);
      const pr = projector(c.width, c.height, top, bottom);
      let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
      for (const w of cloud) { const q = pr.p(w); x0 = Math.min(x0, q[0]); x1 = Math.max(x1, q[0]); y0 = Math.min(y0, q[1]); y1 = Math.max(y1, q[1]); }
      return { x0, x1, y0, y1, W: c.width, H: c.height, top, bottom };
    },
    cusps: (i) => runs[i || 0].cuspsAt(runs[i || 0].shown),
    cuspsAt: (i, t) => runs[i].cuspsAt(t),
    frameTimes: (i) => Array.from(runs[i || 0].t),
    stats: () => ({ drawMs: summary(stats.draws), intervalMs: summary(stats.intervals), pixels: views.map((v) => [v.scene.width, v.scene.height]) }),
    resetStats: () => { stats.draws.length = 0; stats.intervals.length = 0; stats.last = null; },
    ready: false,
  };

  // Capture mode (#capture=T0,T1,FPS,W,H): draw the frames as PNG data URLs
  // into #gm-capture, for `cargo xtask view --png/--gif` (read by --dump-dom).
  function capture(spec) {
    const out = $('gm-capture');
    const lines = [];
    try {
      const [a, b, fps, w, h] = spec.split(',').map(Number);
      if (![a, b, fps, w, h].every(Number.isFinite) || b < a || fps <= 0 || w < 16 || h < 16) {
        throw new Error(`bad capture request \`${spec}\``);
      }
      if (a > T1 + 1e-9) throw new Error(`the capture starts at ${a} s, after the run's end at ${T1} s`);
      // The picture is exactly w x h: the runs side by side share its
      // width, each a scene above its trace strip (a quarter of the height).
      const rw = runs.map((_, k) => (k < runs.length - 1 ? Math.floor(w / runs.length) : w - (runs.length - 1) * Math.floor(w / runs.length)));
      const ph = Math.round(0.3 * h), sh = h - ph;
      if (Math.min(...rw) < 16 || sh < 16) throw new Error(`${w}x${h} px is too small for ${runs.length} runs`);
      const comp = document.createElement('canvas');
      comp.width = w; comp.height = h;
      const cc = comp.getContext('2d');
      const bgs = runs.map((r, k) => panelBackground(r, rw[k], ph, Math.max(11, Math.round(ph / 15))));
      const n = Math.floor((b - a) * fps + 1e-9) + 1;
      for (let i = 0; i < n; i++) {
        const t = a + i / fps;
        let x = 0;
        runs.forEach((r, k) => {
          const tt = Math.min(Math.max(t, r.t0), r.t1);
          const sc = document.createElement('canvas'); sc.width = rw[k]; sc.height = sh;
          const pc = document.createElement('canvas'); pc.width = rw[k]; pc.height = ph;
          drawScene(r, sc.getContext('2d'), rw[k], sh, tt, sceneFont(rw[k], sh, 1));
          drawPanel(r, pc.getContext('2d'), bgs[k], tt);
          cc.drawImage(sc, x, 0);
          cc.drawImage(pc, x, sh);
          cc.strokeStyle = '#ccc'; cc.lineWidth = 1;
          cc.strokeRect(x + 0.5, 0.5, rw[k] - 1, h - 1);
          x += rw[k];
        });
        lines.push(comp.toDataURL('image/png'));
      }
    } catch (e) {
      lines.push(`capture-error: ${e.message}`);
    }
    lines.push('capture-done');
    out.textContent = lines.join('\n');
  }

  const hash = decodeURIComponent(location.hash || '');
  const params = new URLSearchParams(hash.replace(/^#/, ''));
  if (params.has('view')) setView(params.get('view'));
  if (params.has('cam')) {
    const [az, el] = params.get('cam').split(',').map(Number);
    if (Number.isFinite(az) && Number.isFinite(el)) { ui.cam.az = az * DEG; ui.cam.el = Math.max(-90, Math.min(90, el)) * DEG; }
  }
  if (params.get('colour') === 'force') { ui.colour = 'force'; $('gm-colour').value = 'force'; }
  if (params.has('labels')) {
    params.get('labels').split(',').forEach((k) => { if (k in ui.labels) { ui.labels[k] = true; $(`gm-label-${k}`).checked = true; } });
  }
  if (params.get('inset') === 'off') { ui.inset = false; $('gm-inset').checked = false; }
  if (params.has('capture')) {
    capture(params.get('capture'));
  } else {
    if (params.has('t')) setTime(params.get('t'));
    wire();
    drawAll();
    ui.dirty = false;
    requestAnimationFrame(tick);
  }
  window.gastricMill.ready = true;
})();
