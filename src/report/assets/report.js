/* kneeopt report: the page's script (embedded into every report and
 * animation; the data is the JSON document in #ko-data).  Plain SVG, no
 * library, nothing fetched. */
(function () {
  'use strict';
  var D = JSON.parse(document.getElementById('ko-data').textContent);
  var NS = 'http://www.w3.org/2000/svg';
  var app = document.getElementById('app');
  app.textContent = '';

  function el(tag, attrs, kids) {
    var e = document.createElement(tag);
    for (var k in attrs || {}) {
      if (k === 'text') e.textContent = attrs[k]; else e.setAttribute(k, attrs[k]);
    }
    (kids || []).forEach(function (c) { if (c) e.appendChild(c); });
    return e;
  }
  function sv(tag, attrs, parent) {
    var e = document.createElementNS(NS, tag);
    for (var k in attrs || {}) {
      if (k === 'text') e.textContent = attrs[k]; else e.setAttribute(k, attrs[k]);
    }
    if (parent) parent.appendChild(e);
    return e;
  }
  function fmt(v, d) {
    if (v === null || v === undefined || !isFinite(v)) return '-';
    var a = Math.abs(v);
    if (a !== 0 && (a >= 1e6 || a < 1e-3)) return v.toExponential(3);
    return String(+v.toPrecision(d || 5));
  }
  function unitOf(u) { return u ? ' (' + u + ')' : ''; }
  function finite(v) { return v !== null && v !== undefined && isFinite(v); }

  /* ---- tooltip ---- */
  var tip = el('div', {id: 'tip'});
  document.body.appendChild(tip);
  function showTip(ev, text) {
    tip.textContent = text;
    tip.style.display = 'block';
    tip.style.left = (ev.clientX + 14) + 'px';
    tip.style.top = (ev.clientY + 10) + 'px';
  }
  function hideTip() { tip.style.display = 'none'; }

  /* ---- a plot frame: axes with ticks and labels ---- */
  function ticks(lo, hi, n) {
    var span = hi - lo;
    if (!(span > 0)) return [lo];
    var step = Math.pow(10, Math.floor(Math.log10(span / n)));
    var err = span / n / step;
    if (err >= 7.5) step *= 10; else if (err >= 3.5) step *= 5; else if (err >= 1.5) step *= 2;
    var out = [];
    for (var t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step)
      out.push(+t.toPrecision(12));
    return out;
  }
  function extent(vals, pad) {
    var lo = Infinity, hi = -Infinity;
    vals.forEach(function (v) { if (finite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
    if (lo === Infinity) { lo = 0; hi = 1; }
    if (hi === lo) { hi += Math.abs(hi) * 0.05 + 1e-9; lo -= Math.abs(lo) * 0.05 + 1e-9; }
    var p = (hi - lo) * (pad === undefined ? 0.05 : pad);
    return [lo - p, hi + p];
  }
  function plot(parent, w, h, xr, yr, xlabel, ylabel, title) {
    var m = {l: 58, r: 12, t: title ? 20 : 8, b: 38};
    var s = sv('svg', {width: w, height: h, viewBox: '0 0 ' + w + ' ' + h}, parent);
    var X = function (v) { return m.l + (v - xr[0]) / (xr[1] - xr[0]) * (w - m.l - m.r); };
    var Y = function (v) { return h - m.b - (v - yr[0]) / (yr[1] - yr[0]) * (h - m.t - m.b); };
    var g = sv('g', {'class': 'grid'}, s), a = sv('g', {'class': 'axis'}, s);
    ticks(xr[0], xr[1], 6).forEach(function (t) {
      sv('line', {x1: X(t), x2: X(t), y1: m.t, y2: h - m.b}, g);
      sv('text', {x: X(t), y: h - m.b + 14, 'text-anchor': 'middle', text: fmt(t, 6)}, a);
    });
    ticks(yr[0], yr[1], 5).forEach(function (t) {
      sv('line', {x1: m.l, x2: w - m.r, y1: Y(t), y2: Y(t)}, g);
      sv('text', {x: m.l - 4, y: Y(t) + 4, 'text-anchor': 'end', text: fmt(t, 6)}, a);
    });
    sv('rect', {x: m.l, y: m.t, width: w - m.l - m.r, height: h - m.t - m.b,
                fill: 'none', stroke: '#888'}, a);
    sv('text', {x: (m.l + w - m.r) / 2, y: h - 6, 'text-anchor': 'middle', text: xlabel}, a);
    sv('text', {x: 12, y: (m.t + h - m.b) / 2, 'text-anchor': 'middle',
                transform: 'rotate(-90 12 ' + (m.t + h - m.b) / 2 + ')', text: ylabel}, a);
    if (title) sv('text', {x: m.l, y: 13, text: title, 'font-weight': 'bold'}, a);
    var layer = sv('g', {}, s);
    return {svg: s, X: X, Y: Y, layer: layer, m: m, w: w, h: h};
  }
  function linePath(xs, ys, X, Y) {
    var d = '', pen = false;
    for (var i = 0; i < xs.length; i++) {
      if (!finite(ys[i]) || !finite(xs[i])) { pen = false; continue; }
      d += (pen ? 'L' : 'M') + X(xs[i]).toFixed(1) + ',' + Y(ys[i]).toFixed(1);
      pen = true;
    }
    return d;
  }

  /* ---- page frame ---- */
  var head = el('header', {}, [el('h1', {text: D.title}),
    el('div', {'class': 'sub', text: 'kneeopt ' + D.version + (D.problem ? ' \u00b7 ' + D.problem : '')})]);
  app.appendChild(head);
  var main = el('main');
  app.appendChild(main);
  function section(title, id) {
    var s = el('section', id ? {id: id} : {}, [el('h2', {text: title})]);
    main.appendChild(s);
    return s;
  }
  function note(parent, text) { if (text) parent.appendChild(el('div', {'class': 'note', text: text})); }

  /* ---- the selected design's curves beside the nominal's ---- */
  var curveBox = null;
  function drawCurves(parent, theta, sel, ref, others) {
    parent.textContent = '';
    var grid = el('div', {'class': 'curves'});
    parent.appendChild(grid);
    D.cols.forEach(function (c, i) {
      var vals = [];
      [sel, ref].concat(others || []).forEach(function (d) { if (d) vals = vals.concat(d.c[i]); });
      var box = el('div');
      grid.appendChild(box);
      var th = (sel && sel.theta) || theta || (ref && ref.theta) ||
        ((others || []).filter(Boolean)[0] || {}).theta || [0, 90];
      var p = plot(box, 330, 200, extent(th, 0), extent(vals), 'flexion (deg)',
                   c.name + unitOf(c.unit));
      (others || []).forEach(function (d) {
        if (d === sel || !d) return;
        sv('path', {d: linePath(d.theta || theta, d.c[i], p.X, p.Y), fill: 'none',
                    stroke: '#bbb', 'stroke-width': 0.7}, p.layer);
      });
      if (ref && ref !== sel)
        sv('path', {d: linePath(ref.theta || theta, ref.c[i], p.X, p.Y), fill: 'none',
                    stroke: '#d62728', 'stroke-dasharray': '5,3', 'stroke-width': 1.5,
                    id: 'curve-' + i + '-ref'}, p.layer);
      if (sel) {
        sv('path', {d: linePath(th, sel.c[i], p.X, p.Y), fill: 'none', stroke: '#1f6fd1',
                    'stroke-width': 2, id: 'curve-' + i + '-sel',
                    'data-design': String(sel.index)}, p.layer);
        /* failed frames: a red mark at the bottom; folds: a dashed line */
        (sel.fail || []).forEach(function (f) {
          var t = f[0];
          if (f[1] === 'fold' || f[1] === 'branch_jump') {
            var ft = finite(f[2]) ? f[2] : t;
            sv('line', {x1: p.X(ft), x2: p.X(ft), y1: p.m.t, y2: p.h - p.m.b,
                        stroke: '#9467bd', 'stroke-dasharray': '3,2', 'class': 'fold-mark'}, p.layer);
          }
          sv('text', {x: p.X(t), y: p.h - p.m.b - 2, 'text-anchor': 'middle', fill: '#c00',
                      'class': 'fail-mark', text: '\u00d7'}, p.layer)
            .appendChild(sv('title', {text: 'theta ' + fmt(t) + ' deg: ' + f[1]}));
        });
      }
    });
    var leg = el('div', {'class': 'legend'});
    if (sel) leg.appendChild(el('span', {text: '\u2014 ' + sel.label, style: 'color:#1f6fd1'}));
    if (ref && ref !== sel) leg.appendChild(el('span', {text: '- - ' + ref.label, style: 'color:#d62728'}));
    if (others && others.length > 1) leg.appendChild(el('span', {text: '\u2014 the other cases', style: 'color:#999'}));
    leg.appendChild(el('span', {text: '\u00d7 failed frame', style: 'color:#c00'}));
    leg.appendChild(el('span', {text: '\u00a6 fold', style: 'color:#9467bd'}));
    parent.appendChild(leg);
  }

  /* ---- the knee in motion ---- */
  function rot(a, p) {
    var r = a * Math.PI / 180, c = Math.cos(r), s = Math.sin(r);
    return [c * p[0] + s * p[1], -s * p[0] + c * p[1]];
  }
  function place(a, o, xy) {
    var out = [];
    for (var i = 0; i < xy.length; i += 2) {
      var q = rot(a, [xy[i], xy[i + 1]]);
      out.push([q[0] + o[0], q[1] + o[1]]);
    }
    return out;
  }
  var animTimer = null;
  function drawAnim(parent, des) {
    if (animTimer) { clearInterval(animTimer); animTimer = null; }
    parent.textContent = '';
    var A = des && des.anim;
    if (!A) {
      note(parent, des ? 'No animation for ' + des.label + ' (its geometry is invalid, or the model is not the hinged one).' : 'No design selected.');
      return;
    }
    var F = A.f.map(function (r) {
      if (!r[1]) return {theta: r[0], ok: 0, reason: r[2]};
      return {theta: r[0], ok: 1, alpha: r[2], T: [r[3], r[4]], hinge: [r[5], r[6]],
              qo: [r[7], r[8]], qi: [r[9], r[10]], lo: [r[11], r[12]], li: [r[13], r[14]],
              cp: [r[15], r[16]], Fq: [r[17], r[18]], Fpl: [r[19], r[20]], Fr: [r[21], r[22]],
              tib: [[r[23], r[24]], [r[25], r[26]]], ma: r[27], reason: r[28]};
    });
    /* the view: every frame's surfaces, hinge, ligament and contact */
    var xs = [], ys = [], fmax = 0;
    F.forEach(function (f) {
      if (!f.ok) return;
      place(f.theta, f.hinge, A.fem).concat(place(f.alpha, f.T, A.pat), A.fem2 ? place(f.theta, f.hinge, A.fem2) : [],
        [f.hinge, f.lo, f.li, f.cp, f.qi, f.tib[0], f.tib[1]]).forEach(function (q) { xs.push(q[0]); ys.push(q[1]); });
      [f.Fq, f.Fpl, f.Fr].forEach(function (v) { fmax = Math.max(fmax, Math.hypot(v[0], v[1])); });
    });
    var xr = extent(xs, 0.12), yr = extent(ys, 0.12);
    var W = 440, sc = W / (xr[1] - xr[0]), H = Math.min(560, Math.max(240, (yr[1] - yr[0]) * sc));
    sc = Math.min(sc, H / (yr[1] - yr[0]));
    var cx = (xr[0] + xr[1]) / 2, cy = (yr[0] + yr[1]) / 2;
    var P = function (q) { return [(W / 2 + (q[0] - cx) * sc), (H / 2 - (q[1] - cy) * sc)]; };
    var pts = function (qs) { return qs.map(function (q) { var p = P(q); return p[0].toFixed(2) + ',' + p[1].toFixed(2); }).join(' '); };
    var svg = sv('svg', {width: W, height: H, viewBox: '0 0 ' + W + ' ' + H, id: 'anim-svg',
                         style: 'background:#fdfdfd;border:1px solid #eee'});
    sv('text', {x: 6, y: 14, text: 'tibial frame; 1 cm = ' + sc.toFixed(0) + ' px; forces: ' +
                fmt(fmax, 4) + ' N = 3 cm'}, svg);
    var defs = sv('defs', {}, svg);
    ['#8c564b', '#e377c2', '#d62728'].forEach(function (c, k) {
      var mk = sv('marker', {id: 'arrow' + k, viewBox: '0 0 10 10', refX: 9, refY: 5, markerWidth: 5,
                             markerHeight: 5, orient: 'auto-start-reverse'}, defs);
      sv('path', {d: 'M0,0L10,5L0,10z', fill: c}, mk);
    });
    var tibia = sv('line', {stroke: '#bbb', 'stroke-width': 6, 'stroke-linecap': 'round'}, svg);
    var patBody = sv('polygon', {fill: '#2ca02c', opacity: 0.12, stroke: 'none'}, svg);
    var fem = sv('polyline', {id: 'anim-femur', fill: 'none', stroke: '#555', 'stroke-width': 3}, svg);
    var fem2 = sv('polyline', {fill: 'none', stroke: '#555', 'stroke-width': 2, 'stroke-dasharray': A.fem2 ? '' : '0,1'}, svg);
    var natural = A.model === 'natural';
    var pat = sv('polyline', {id: 'anim-patella', fill: 'none', stroke: '#2ca02c', 'stroke-width': 3}, svg);
    var quad = sv('line', {stroke: '#8c564b', 'stroke-width': 1.5}, svg);
    var lig = sv('line', {stroke: '#e377c2', 'stroke-width': 1.5}, svg);
    var hinge = sv('circle', {r: 4, fill: '#fff', stroke: '#000'}, svg);
    var tib = sv('rect', {width: 8, height: 8, fill: '#555'}, svg);
    var cp = sv('circle', {r: 3.5, fill: '#d62728'}, svg);
    var arrows = ['#8c564b', '#e377c2', '#d62728'].map(function (c, k) {
      return sv('line', {stroke: c, 'stroke-width': 2.5, opacity: 0.75, 'class': 'force',
                         'marker-end': 'url(#arrow' + k + ')'}, svg);
    });
    var fail = sv('text', {x: W / 2, y: H / 2, 'text-anchor': 'middle', 'class': 'failed',
                           fill: '#c00', 'font-size': 16}, svg);
    var read = el('div', {'class': 'readout'});
    var slider = el('input', {type: 'range', min: 0, max: F.length - 1, value: 0, step: 1, id: 'anim-slider'});
    var play = el('button', {type: 'button', id: 'anim-play', text: '\u25b6 play'});
    var ctl = el('div', {'class': 'controls'}, [play, slider, el('span', {text: 'flexion'})]);
    parent.appendChild(ctl);
    parent.appendChild(svg);
    parent.appendChild(read);
    parent.appendChild(el('div', {'class': 'legend'}, [
      el('span', {text: '\u2014 femur', style: 'color:#555'}), el('span', {text: '\u2014 patella', style: 'color:#2ca02c'}),
      el('span', {text: '\u2014 quadriceps, Fq', style: 'color:#8c564b'}), el('span', {text: '\u2014 ligament, Fpl', style: 'color:#e377c2'}),
      el('span', {text: '\u25cf contact, Fr', style: 'color:#d62728'}),
      el('span', {text: natural ? '\u25cb femoral origin (condyle centre)' : '\u25cb hinge'}),
      el('span', {text: natural ? '\u25a0 tibial tubercle; grey bar: tibial plateau' : '\u25a0 ligament insertion (tibia)', style: 'color:#555'}),
      el('span', {text: 'arrows: the forces on the patella', style: 'color:#555'})]));
    var L = 3 * sc / (fmax || 1);
    function arrow(line, at, v) {
      var a = P(at);
      line.setAttribute('x1', a[0]); line.setAttribute('y1', a[1]);
      line.setAttribute('x2', a[0] + v[0] * L); line.setAttribute('y2', a[1] - v[1] * L);
    }
    function setLine(line, a, b) {
      var p = P(a), q = P(b);
      line.setAttribute('x1', p[0]); line.setAttribute('y1', p[1]);
      line.setAttribute('x2', q[0]); line.setAttribute('y2', q[1]);
    }
    var lastOk = null;
    function show(i) {
      var f = F[i];
      var kids = [fem, fem2, pat, patBody, tibia, quad, lig, hinge, tib, cp].concat(arrows);
      if (!f.ok) {
        fail.textContent = 'frame failed at ' + fmt(f.theta) + ' deg: ' + f.reason;
        kids.forEach(function (k) { k.setAttribute('opacity', 0.15); });
        read.textContent = 'theta ' + fmt(f.theta) + ' deg: no equilibrium (' + f.reason + ')';
        return;
      }
      kids.forEach(function (k) { k.setAttribute('opacity', arrows.indexOf(k) >= 0 ? 0.75 : k === patBody ? 0.12 : 1); });
      fail.textContent = f.reason !== 'ok' ? f.reason + ' at ' + fmt(f.theta) + ' deg' : '';
      fem.setAttribute('points', pts(place(f.theta, f.hinge, A.fem)));
      if (A.fem2) fem2.setAttribute('points', pts(place(f.theta, f.hinge, A.fem2)));
      var patPts = place(f.alpha, f.T, A.pat);
      pat.setAttribute('points', pts(patPts));
      /* the patella as a body: its surface and the two tendon attachments */
      patBody.setAttribute('points', pts(patPts.concat([f.qi, f.lo])));
      setLine(tibia, f.tib[0], f.tib[1]);
      pat.setAttribute('data-origin', f.T[0] + ',' + f.T[1]);
      setLine(quad, f.qi, f.qo);
      setLine(lig, f.lo, f.li);
      var h = P(f.hinge); hinge.setAttribute('cx', h[0]); hinge.setAttribute('cy', h[1]);
      var t = P(f.li); tib.setAttribute('x', t[0] - 4); tib.setAttribute('y', t[1] - 4);
      var c = P(f.cp); cp.setAttribute('cx', c[0]); cp.setAttribute('cy', c[1]);
      arrow(arrows[0], f.qi, f.Fq); arrow(arrows[1], f.lo, f.Fpl); arrow(arrows[2], f.cp, f.Fr);
      var n = function (v) { return fmt(Math.hypot(v[0], v[1]), 5); };
      read.textContent = 'theta ' + fmt(f.theta) + ' deg   alpha ' + fmt(f.alpha) + ' deg   patella at (' +
        fmt(f.T[0]) + ', ' + fmt(f.T[1]) + ') cm\nFq ' + n(f.Fq) + ' N   Fpl ' + n(f.Fpl) + ' N   Fr ' +
        n(f.Fr) + ' N   ma_eff ' + fmt(f.ma) + ' cm   contact (' + fmt(f.cp[0]) + ', ' + fmt(f.cp[1]) + ') cm';
      lastOk = i;
    }
    slider.addEventListener('input', function () { show(+slider.value); });
    play.addEventListener('click', function () {
      if (animTimer) { clearInterval(animTimer); animTimer = null; play.textContent = '\u25b6 play'; return; }
      play.textContent = '\u275a\u275a pause';
      animTimer = setInterval(function () {
        var i = (+slider.value + 1) % F.length;
        slider.value = i;
        show(i);
      }, 60);
    });
    show(0);
  }

  /* ---- metadata ---- */
  function metaTable(parent, rows) {
    var t = el('table', {'class': 'meta'});
    rows.forEach(function (r) {
      if (r[1] === undefined || r[1] === null || r[1] === '') return;
      t.appendChild(el('tr', {}, [el('td', {text: r[0]}), el('td', {text: String(r[1])})]));
    });
    parent.appendChild(t);
  }

  /* =============================================================== search */
  function search() {
    var R = D.run || {}, V = D.vars, O = D.objs;
    var byIndex = {};
    D.front.forEach(function (d) { byIndex[d.index] = d; });
    var meta = section('Run');
    var nEval = R.evaluations, nFeas = R.feasible;
    metaTable(meta, [
      ['problem', R.problem], ['algorithm', R.algorithm + (R.options && R.options.length ? ' ' + R.options.join(' ') : '')],
      ['seed', R.seed], ['status', R.status],
      ['evaluations', nEval], ['feasible', finite(nEval) && nEval > 0 ? nFeas + ' (' + (100 * nFeas / nEval).toFixed(1) + ' %)' : nFeas],
      ['Pareto designs', D.front_rows.length],
      ['hypervolume', finite(R.hypervolume) ? fmt(R.hypervolume, 6) + ' (reference: ' + (R.hypervolume_reference || '') + ')' : '-'],
      ['wall time', finite(R.wall_time_s) ? fmt(R.wall_time_s, 4) + ' s' : '-'],
      ['run by', 'kneeopt ' + (R.kneeopt_version || '?')], ['command', R.command],
      ['report by', 'kneeopt ' + D.version]]);
    note(meta, D.note);
    if (D.note2 && D.note2 !== D.note) note(meta, D.note2);

    /* the front */
    var fs = section('Pareto front', 'front');
    var pair = [0, Math.min(1, O.length - 1)];
    var pickers = el('div', {'class': 'controls'});
    if (O.length >= 3) {
      ['x', 'y'].forEach(function (ax, k) {
        var s = el('select', {id: 'pick-' + ax});
        O.forEach(function (o, j) { var opt = el('option', {value: j, text: o.name}); if (j === pair[k]) opt.selected = true; s.appendChild(opt); });
        s.addEventListener('change', function () { pair[k] = +s.value; drawFront(); });
        pickers.appendChild(el('label', {text: ax + ': '}));
        pickers.appendChild(s);
      });
      pickers.appendChild(el('span', {text: 'a projection of a ' + O.length + '-objective front onto two of them'}));
    }
    fs.appendChild(pickers);
    var frontBox = el('div');
    fs.appendChild(frontBox);
    var legend = el('div', {'class': 'legend'});
    fs.appendChild(legend);
    var pcBox = el('div');
    fs.appendChild(pcBox);

    var reasonColors = ['#ff7f0e', '#9467bd', '#8c564b', '#e377c2', '#bcbd22', '#17becf', '#7f7f7f', '#ff7f0e'];
    var counts = (D.cloud && D.cloud.counts) || R.infeasible || {};
    var reasons = Object.keys(counts);
    function rcolor(r) { var i = reasons.indexOf(r); return reasonColors[(i < 0 ? 0 : i) % reasonColors.length]; }
    function designText(label, v, o) {
      var s = label;
      if (v) V.forEach(function (x, j) { s += '\n' + x.key + ' = ' + fmt(v[j], 6) + (x.unit ? ' ' + x.unit : ''); });
      O.forEach(function (x, j) { s += '\n' + x.name + ' = ' + fmt(o[j], 6) + (x.unit ? ' ' + x.unit : '') + ' (' + x.sense + ')'; });
      return s;
    }
    var selected = D.front.length ? D.front[0] : null;
    function drawFront() {
      frontBox.textContent = '';
      legend.textContent = '';
      var a = pair[0], b = pair[1], nv = V.length;
      var xs = [], ys = [];
      D.front_rows.forEach(function (r) { xs.push(r[1 + a]); ys.push(r[1 + b]); });
      xs.push(O[a].nominal); ys.push(O[b].nominal);
      var cl = D.cloud;
      if (cl) [cl.feasible, cl.infeasible].forEach(function (L) {
        L.forEach(function (r) { xs.push(r[nv + a]); ys.push(r[nv + b]); });
      });
      var p = plot(frontBox, 680, 440, extent(xs), extent(ys),
        O[a].name + unitOf(O[a].unit) + ', ' + O[a].sense,
        O[b].name + unitOf(O[b].unit) + ', ' + O[b].sense);
      if (cl) {
        /* one listener for the sample: a point names its row */
        var cloudLayer = sv('g', {}, p.layer);
        cl.feasible.forEach(function (r, i) {
          sv('circle', {cx: p.X(r[nv + a]), cy: p.Y(r[nv + b]), r: 2.5, 'class': 'cloud-pt',
                        'data-row': 'f' + i}, cloudLayer);
        });
        cl.infeasible.forEach(function (r, i) {
          var x = p.X(r[nv + a]), y = p.Y(r[nv + b]), c = rcolor(r[nv + O.length]);
          sv('path', {d: 'M' + (x - 2.5) + ',' + (y - 2.5) + 'l5,5m0,-5l-5,5', stroke: c, 'class': 'inf-pt',
                      'data-row': 'i' + i}, cloudLayer);
        });
        cloudLayer.addEventListener('mousemove', function (ev) {
          var k = ev.target.getAttribute('data-row');
          if (!k) return;
          var inf = k[0] === 'i', r = (inf ? cl.infeasible : cl.feasible)[+k.slice(1)];
          var label = inf ? 'infeasible: ' + r[nv + O.length] + (r[nv + O.length + 1] ? ' (' + r[nv + O.length + 1] + ')' : '')
                          : 'feasible (not on the front)';
          if (cl.variables === false) label += '\n(design variables not kept by this run)';
          showTip(ev, designText(label, cl.variables === false ? null : r.slice(0, nv), r.slice(nv, nv + O.length)));
        });
        cloudLayer.addEventListener('mouseleave', hideTip);
      }
      /* the nominal, marked and labelled */
      if (finite(O[a].nominal) && finite(O[b].nominal)) {
        var nx = p.X(O[a].nominal), ny = p.Y(O[b].nominal);
        var nm = sv('path', {d: 'M' + nx + ',' + (ny - 7) + 'l7,7l-7,7l-7,-7z', 'class': 'nominal-pt', id: 'nominal-pt'}, p.layer);
        sv('text', {x: nx + 9, y: ny - 6, text: 'nominal', 'font-weight': 'bold', fill: '#d62728'}, p.layer);
        nm.addEventListener('mousemove', function (ev) { showTip(ev, designText('nominal design', V.map(function (x) { return x.nominal; }), O.map(function (o) { return o.nominal; }))); });
        nm.addEventListener('mouseleave', hideTip);
        nm.addEventListener('click', function () { select(D.nominal); });
      }
      D.front_rows.forEach(function (r) {
        var d = byIndex[r[0]];
        var c = sv('circle', {cx: p.X(r[1 + a]), cy: p.Y(r[1 + b]), r: 5,
                              'class': 'front-pt' + (selected && d === selected ? ' sel' : ''),
                              'data-index': String(r[0])}, p.layer);
        c.addEventListener('mousemove', function (ev) {
          showTip(ev, designText('design ' + r[0] + ' (Pareto)' + (d ? '' : '; no curves in this report'),
                                 r.slice(1 + O.length), r.slice(1, 1 + O.length)));
        });
        c.addEventListener('mouseleave', hideTip);
        c.addEventListener('click', function () { if (d) select(d); });
      });
      legend.appendChild(el('span', {text: '\u25cf Pareto design (' + D.front_rows.length + '; click to select)', style: 'color:#1f6fd1'}));
      legend.appendChild(el('span', {text: '\u25c6 nominal', style: 'color:#d62728'}));
      if (cl) {
        legend.appendChild(el('span', {text: '\u25cf other feasible (' + cl.feasible_rows + '; ' + cl.feasible.length + ' drawn, from ' + D.cloud_source + ')', style: 'color:#999'}));
        if (cl.variables === false) legend.appendChild(el('span', {text: 'the run kept no design variables of these evaluations: objectives only'}));
      } else {
        legend.appendChild(el('span', {text: 'neither evaluations.csv nor evaluations.bin in the directory: the other evaluations are not drawn'}));
      }
      reasons.forEach(function (r) {
        legend.appendChild(el('span', {text: '\u00d7 infeasible, ' + r + ': ' + counts[r], style: 'color:' + rcolor(r)}));
      });
      if (cl) legend.appendChild(el('span', {text: '(infeasible designs drawn only where their objectives are finite)'}));
      if (!D.front_rows.length) note(frontBox, 'The front is empty: no feasible design was found.');
      if (D.front.length < D.front_rows.length)
        note(frontBox, 'The curves and animations of the first ' + D.front.length + ' of the ' + D.front_rows.length +
             ' Pareto designs are in this report (the others: kneeopt animate with their --set values).');
      if (D.curve_stride > 1 || D.anim_frames < 91)
        note(frontBox, 'A large front: the curves are drawn at one frame in ' + D.curve_stride + ' and the animation in at most ' +
             D.anim_frames + ' frames, to keep the page small (failed frames and folds are marked at their own angles).');
    }
    function drawParallel() {
      if (O.length < 3) return;
      pcBox.textContent = '';
      pcBox.appendChild(el('h2', {text: 'Parallel coordinates (every objective; the selected design in orange)'}));
      var w = 680, h = 260, m = 70;
      var s = sv('svg', {width: w, height: h, id: 'parallel'}, pcBox);
      var rng = O.map(function (o, j) { return extent(D.front_rows.map(function (r) { return r[1 + j]; }).concat([o.nominal])); });
      var nO = O.length;
      var X = function (j) { return m + j * (w - 2 * m) / (O.length - 1); };
      var Y = function (j, v) { return h - 30 - (v - rng[j][0]) / (rng[j][1] - rng[j][0]) * (h - 60); };
      O.forEach(function (o, j) {
        sv('line', {x1: X(j), x2: X(j), y1: 30, y2: h - 30, stroke: '#888'}, s);
        sv('text', {x: X(j), y: 14, 'text-anchor': 'middle', text: o.name + unitOf(o.unit)}, s);
        sv('text', {x: X(j), y: 26, 'text-anchor': 'middle', text: fmt(rng[j][1], 4)}, s);
        sv('text', {x: X(j), y: h - 16, 'text-anchor': 'middle', text: fmt(rng[j][0], 4)}, s);
      });
      function poly(vals, attrs) {
        var pts = vals.map(function (v, j) { return X(j) + ',' + Y(j, v); }).join(' ');
        attrs.points = pts; attrs.fill = 'none';
        return sv('polyline', attrs, s);
      }
      D.front_rows.forEach(function (r) {
        var d = byIndex[r[0]];
        var pl = poly(r.slice(1, 1 + nO), {stroke: d === selected ? '#ff8c00' : '#1f6fd1', 'stroke-width': d === selected ? 3 : 1, opacity: 0.8});
        pl.addEventListener('click', function () { if (d) select(d); });
      });
      poly(O.map(function (o) { return o.nominal; }), {stroke: '#d62728', 'stroke-dasharray': '5,3', 'stroke-width': 2});
    }

    /* the selected design */
    var ss = section('Selected design', 'selected');
    var selHead = el('div', {id: 'sel-head'});
    ss.appendChild(selHead);
    curveBox = el('div', {id: 'curves'});
    ss.appendChild(curveBox);
    var as = section('The knee in motion (selected design)', 'anim');
    var animBox = el('div');
    as.appendChild(animBox);
    var vs = section('Variables against their bounds', 'bounds');
    var boundsBox = el('div');
    vs.appendChild(boundsBox);

    function drawBounds() {
      boundsBox.textContent = '';
      var w = 520, rowH = 34;
      var s = sv('svg', {width: w + 220, height: rowH * V.length + 10}, boundsBox);
      var calls = [];
      V.forEach(function (x, j) {
        var y = 10 + rowH * j + 14, X = function (v) { return 200 + (v - x.lower) / (x.upper - x.lower) * (w - 20); };
        sv('text', {x: 0, y: y + 4, text: x.key + unitOf(x.unit)}, s);
        sv('line', {x1: X(x.lower), x2: X(x.upper), y1: y, y2: y, stroke: '#aaa', 'stroke-width': 6}, s);
        sv('text', {x: X(x.lower), y: y + 17, 'text-anchor': 'middle', text: fmt(x.lower, 4)}, s);
        sv('text', {x: X(x.upper), y: y + 17, 'text-anchor': 'middle', text: fmt(x.upper, 4)}, s);
        var tol = 0.01 * (x.upper - x.lower), lo = 0, hi = 0;
        D.front.forEach(function (d) {
          var v = d.v[j];
          if (v <= x.lower + tol) lo++;
          if (v >= x.upper - tol) hi++;
          sv('circle', {cx: X(v), cy: y, r: 3, fill: '#1f6fd1', opacity: 0.35}, s);
        });
        sv('path', {d: 'M' + X(x.nominal) + ',' + (y - 8) + 'l5,8l-5,8l-5,-8z', fill: '#d62728'}, s);
        if (selected && selected.v) sv('circle', {cx: X(selected.v[j]), cy: y, r: 5, fill: '#ff8c00', stroke: '#000'}, s);
        var n = D.front.length, msg = [];
        if (lo) msg.push('at its lower bound in ' + lo + ' of ' + n);
        if (hi) msg.push('at its upper bound in ' + hi + ' of ' + n);
        if (msg.length) {
          calls.push(x.key + ' is ' + msg.join(' and ') + ' Pareto designs (within 1 % of the range): widen that bound to see whether the front goes further');
          sv('text', {x: w + 190, y: y + 4, text: '\u2190 on a bound', fill: '#b35900', 'font-weight': 'bold'}, s);
        }
      });
      calls.forEach(function (c) { boundsBox.appendChild(el('div', {'class': 'bound-hit', text: c})); });
      if (!calls.length && D.front.length) boundsBox.appendChild(el('div', {text: 'No variable sits on a bound along the front.'}));
      boundsBox.appendChild(el('div', {'class': 'legend'}, [el('span', {text: '\u25cf Pareto designs', style: 'color:#1f6fd1'}),
        el('span', {text: '\u25c6 nominal', style: 'color:#d62728'}), el('span', {text: '\u25cf selected', style: 'color:#ff8c00'})]));
    }
    function select(d) {
      selected = d;
      selHead.textContent = '';
      if (d) {
        selHead.appendChild(el('div', {id: 'sel-label', 'data-index': String(d.index), text: designText(d.label, d.v, d.o).replace(/\n/g, ';  ')}));
        if (d.feasible === 0) note(selHead, 'infeasible: ' + d.reason + (d.detail ? ' (' + d.detail + ')' : ''));
      }
      drawFront();
      drawParallel();
      drawCurves(curveBox, D.theta, d, D.nominal);
      drawBounds();
      drawAnim(animBox, d);
    }
    select(selected || D.nominal);
  }

  /* =============================================================== study */
  function study() {
    var meta = section('Study');
    var cases = D.cases;
    var cols = D.summary_cols;
    metaTable(meta, [['directory', D.dir], ['cases', cases.length], ['varied', D.keys.join(', ')], ['report by', 'kneeopt ' + D.version]]);
    var failed = cases.filter(function (c) { return !c.curves; }).length;
    if (failed) note(meta, failed + ' cases have no curve file (the case failed; see summary.csv, column error)');
    var ss = section('Cases', 'cases');
    var sel = el('select', {id: 'case-select'});
    function label(c) {
      return 'case ' + c.row[0] + ': ' + D.keys.map(function (k) { return k + ' = ' + fmt(c.row[cols.indexOf(k)], 6); }).join(', ');
    }
    cases.forEach(function (c, i) { sel.appendChild(el('option', {value: i, text: label(c)})); });
    var prev = el('button', {type: 'button', text: '\u25c0'}), next = el('button', {type: 'button', text: '\u25b6'});
    ss.appendChild(el('div', {'class': 'controls'}, [prev, sel, next]));
    var info = el('div', {'class': 'readout', style: 'column-count:3;column-gap:24px'});
    ss.appendChild(info);
    var box = el('div', {id: 'curves'});
    ss.appendChild(box);
    var all = cases.map(function (c) { return c.curves; }).filter(Boolean);
    function show(i) {
      var c = cases[i];
      sel.value = i;
      var t = '';
      cols.forEach(function (k, j) {
        var v = c.row[j];
        if (j && k !== 'file') t += k + ' = ' + (typeof v === 'number' || v === null ? fmt(v, 6) : v) + '\n';
      });
      info.textContent = t;
      drawCurves(box, null, c.curves, cases[0].curves && i !== 0 ? cases[0].curves : null, all);
      if (!c.curves) note(box, 'case ' + c.row[0] + ' has no curves: it failed (' + (c.row[cols.indexOf('error')] || 'see summary.csv') + ')');
    }
    sel.addEventListener('change', function () { show(+sel.value); });
    prev.addEventListener('click', function () { show((+sel.value + cases.length - 1) % cases.length); });
    next.addEventListener('click', function () { show((+sel.value + 1) % cases.length); });
    if (cases.length) show(0); else note(ss, 'The study has no cases.');
  }

  /* =============================================================== animate */
  function animate() {
    var meta = section('Design');
    var d = D.nominal, rows = [['problem', D.problem], ['report by', 'kneeopt ' + D.version]];
    if (D.vars && d.v) D.vars.forEach(function (x, j) { rows.push([x.key, fmt(d.v[j], 6) + (x.unit ? ' ' + x.unit : '')]); });
    if (D.objs && d.o) D.objs.forEach(function (x, j) { rows.push([x.name, fmt(d.o[j], 6) + (x.unit ? ' ' + x.unit : '')]); });
    if (d.feasible !== undefined) rows.push(['verdict', d.feasible ? 'feasible' : 'infeasible: ' + d.reason + ' ' + d.detail]);
    metaTable(meta, rows);
    var as = section('The knee in motion', 'anim');
    var box = el('div');
    as.appendChild(box);
    drawAnim(box, d);
    var cs = section('Curves', 'selected');
    curveBox = el('div', {id: 'curves'});
    cs.appendChild(curveBox);
    drawCurves(curveBox, D.theta, d, null);
  }

  try {
    if (D.kind === 'search') search();
    else if (D.kind === 'study') study();
    else animate();
    document.body.setAttribute('data-ready', '1');
  } catch (e) {
    app.appendChild(el('div', {'class': 'note', text: 'The report could not be drawn: ' + e}));
    document.body.setAttribute('data-ready', 'error');
    throw e;
  }
})();
