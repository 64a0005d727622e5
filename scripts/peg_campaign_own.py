#!/usr/bin/env python3
"""PEG's own conditions over the kept PEG flight folders of a campaign (`flights/*-peg`):
radius, speed, flight-path angle within the gate's tolerances and the orbit-plane angle
between the cut-off state and the target within the gate's heading tolerance (the
judgement of cosim's `batch::judge::peg_targets`), with |plane| p50/p99/max and the split
by the drawn kc. Usage: peg_campaign_own.py CAMPAIGN_OUT"""
import csv, json, math, os, sys
out = sys.argv[1]
R = 6378137.0
def cart(s):
    r = R + s["h_m"]; lon, lat = math.radians(s["lon_deg"]), math.radians(s["lat_deg"])
    g, c, v = math.radians(s["gamma_deg"]), math.radians(s["chi_deg"]), s["v_mps"]
    east = (-math.sin(lon), math.cos(lon), 0.0)
    north = (-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat))
    up = (math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat))
    pos = tuple(r * u for u in up)
    vel = tuple(v * (math.cos(g) * math.cos(c) * e + math.cos(g) * math.sin(c) * n + math.sin(g) * u) for e, n, u in zip(east, north, up))
    return pos, vel
def cross(a, b): return (a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0])
def norm(a): return math.sqrt(sum(x*x for x in a))
def plane_deg(a, b):
    na, nb = cross(*cart(a)), cross(*cart(b))
    return math.degrees(math.atan2(norm(cross(na, nb)), sum(x*y for x, y in zip(na, nb))))
kc = {int(r["index"]): float(r["perturbation.alpha_fault.kc"]) for r in csv.DictReader(open(os.path.join(out, "rows.csv"))) if r["mode"] == "peg"}
res = []
for d in sorted(os.listdir(os.path.join(out, "flights"))):
    if not d.endswith("-peg"): continue
    s = json.load(open(os.path.join(out, "flights", d, "summary.json")))
    t = s["terminal"]; a, b = t["state"], t["target"]
    p = plane_deg(a, b)
    met = abs(a["h_m"]-b["h_m"]) <= 1.0 and abs(a["v_mps"]-b["v_mps"]) <= 0.01 and abs(a["gamma_deg"]-b["gamma_deg"]) <= 1e-4 and p <= 1e-4
    res.append((int(d.split("-")[0]), p, met))
def q(v, f): v = sorted(v); return v[min(len(v)-1, max(0, math.ceil(f*len(v))-1))]
planes = [p for _, p, _ in res]
print(f"{len(res)} PEG flights; own conditions (h, V, gamma, plane) met in {sum(m for *_, m in res)}")
print(f"|plane| deg p50 {q(planes,.5):.3g} p99 {q(planes,.99):.3g} max {max(planes):.3g}")
for lo, hi in ((0.85, 0.9), (0.9, 0.95), (0.95, 0.99), (0.99, 1.0001)):
    sel = [(p, m) for i, p, m in res if lo <= kc[i] < hi]
    if sel: print(f"kc in [{lo}, {min(hi,1.0)}): {len(sel)} flights, own conditions met {sum(m for _, m in sel)}, plane p50 {q([p for p, _ in sel], .5):.3g} deg")
