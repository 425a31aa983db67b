"""The library candidates of the explore page, on the rows of an explore.html: writes
OUT/echarts-NAME.html and OUT/plotly-NAME.html (ECharts' parallel series, Plotly's WebGL
parcoords) holding the same embedded rows, each exposing `bench.ready`, `bench.render_ms`
and `bench.brush(axis, lo, hi)` for tools/explore_bench/run.py.

    npm install echarts@6.1.0 plotly.js-dist-min@3.7.0      (in NPM_DIR)
    python3 tools/explore_bench/make.py NPM_DIR OUT DIR...   (DIR: folders holding explore.html)
"""
import re, sys, pathlib
npm, out, dirs = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3:]
lib = {"echarts": (npm / "node_modules/echarts/dist/echarts.min.js").read_text(),
       "plotly": (npm / "node_modules/plotly.js-dist-min/plotly.min.js").read_text()}
DECODE = r"""
const D = JSON.parse(document.getElementById("data").textContent);
const f64 = (b64) => { const s = atob(b64); const u = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i); return new Float64Array(u.buffer); };
const N = D.rows; const cols = D.columns.map(c => { const v = f64(c.values); let lo=Infinity, hi=-Infinity;
  for (const x of v) { if (x<lo) lo=x; if (x>hi) hi=x; } return {name:c.name,label:c.label,v,lo,hi}; });
const nextFrame = () => new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
window.bench = {};
"""
ECH = r"""
const chart = echarts.init(document.getElementById("c"), null, {renderer: "canvas", width: 1600, height: 440});
const data = new Array(N); for (let i = 0; i < N; i++) { const r = new Array(cols.length);
  for (let k = 0; k < cols.length; k++) r[k] = cols[k].v[i]; data[i] = r; }
const done = () => new Promise(r => chart.on("finished", function h() { chart.off("finished", h); r(); }));
let p = done();
chart.setOption({animation:false, parallelAxis: cols.map((c,k)=>({id:"a"+k, dim:k, name:c.label, min:c.lo, max:c.hi})),
  parallel:{left:40,right:40,top:60,bottom:30},
  series:[{type:"parallel", data, lineStyle:{width:1, opacity:0.15}, inactiveOpacity:0.02, activeOpacity:1}]});
p.then(async () => { bench.render_ms = performance.now(); bench.ready = true; });
bench.brush = async (k, lo, hi) => { const t = performance.now(); const q = done();
  chart.dispatchAction({type:"axisAreaSelect", parallelAxisId:"a"+k, intervals:[[lo,hi]]}); await q; await nextFrame();
  return performance.now() - t; };
"""
PLO = r"""
const gd = document.getElementById("c");
Plotly.newPlot(gd, [{type:"parcoords", line:{color:"#1f77b4"}, dimensions: cols.map(c=>({label:c.label, values: Array.from(c.v), range:[c.lo,c.hi]}))}],
  {width:1600, height:440}).then(async () => { await nextFrame(); bench.render_ms = performance.now(); bench.ready = true; });
bench.brush = async (k, lo, hi) => { const t = performance.now(); const u = {}; u["dimensions[" + k + "].constraintrange"] = [[lo, hi]];
  await Plotly.restyle(gd, u); await nextFrame(); return performance.now() - t; };
"""
for d in dirs:
    ds = pathlib.Path(d).name
    html = (pathlib.Path(d) / "explore.html").read_text()
    data = re.search(r'<script type="application/json" id="data">(.*?)</script>', html, re.S).group(1)
    for name, glue in [("echarts", ECH), ("plotly", PLO)]:
        page = (f'<!DOCTYPE html><html><head><meta charset="utf-8"></head><body><div id="c"></div>'
                f'<script type="application/json" id="data">{data}</script><script>{lib[name]}</script>'
                f'<script>{DECODE}{glue}</script></body></html>')
        (out / f"{name}-{ds}.html").write_text(page)
