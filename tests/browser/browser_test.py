"""The HTML report in real browsers (Debian's chromium, headless, WebGL on
SwiftShader; with --firefox also Debian's Firefox ESR on a virtual X display,
WebGL on Mesa): the README's main job (CesiumMan's walk made by dual quaternion
skinning, every 5th pose held out) fitted with --html, --heatmap and
--report, then the page opened from file://.

What is asserted comes from the page's own state (#skinfit-state, written when
the address has #selftest, after the page drove its own example picker) and is
checked against what other code wrote:
  - the mesh has the rig's vertex count (the report's);
  - the rest view's colours are the heatmap glTF's COLOR_0 (written by the C++
    heatmap writer) at evenly spaced vertices;
  - the picker switches to the first held-out example; the page's rmse for it
    (its own skinning against its quantized target) is the report's, to within
    what the 16-bit quantization allows, and its colours are the documented
    ramp of the distance to the example's OBJ target;
  - skinned with the rig's own weights, the held-out example's rmse is the
    report's for the input weights;
  - a drag turns the camera about its centre, the wheel zooms; a click on the
    mesh shows that vertex's error (its distance to the OBJ target) and its
    influences;
  - (Firefox) the same, and the same rmse as Chromium's;
  - a fit with helper bones and MWE: the page's rmse of the held-out example
    with the helpers' skinning matrices, and with the MWE coefficients, is
    the report's; the page plays the rig's range of motion (which no fit saw)
    with the helpers driven by pipeline/viewer/helpers.js, at skinfit's own
    positions (`rom`, `helpers-bake`, `pose`) to 1e-6 of the diagonal on the
    4 frames where the helpers move the skin most;
  - the default view's Chromium screenshot (kept in --artifacts) resembles the
    reference image loosely: the share of the 3D view the figure covers and
    the dominant hue of each part of it.

Run by ctest (label "browser"):
  python3 browser_test.py --skinfit BIN --chromium chromium --fixtures DIR
      --work DIR --reference PNG --artifacts DIR [--firefox firefox-esr] [--write-reference]
"""
import argparse
import colorsys
import html
import json
import math
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import zlib

WINDOW = (1280, 800)


def run(cmd, **kw):
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def chromium(binary, url, extra):
    profile = tempfile.mkdtemp(prefix="skinfit_chromium_")
    try:
        cmd = [binary, "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
               "--enable-unsafe-swiftshader", "--no-first-run", "--disable-extensions",
               "--user-data-dir=" + profile, "--window-size=%d,%d" % WINDOW,
               "--virtual-time-budget=30000"] + extra + [url]
        print("+", " ".join(cmd), flush=True)
        return subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300).stdout
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def chromium_state(binary, page):
    """The page's #selftest state, from the DOM headless Chromium dumps."""
    dom = chromium(binary, "file://" + os.path.abspath(page) + "#selftest", ["--dump-dom"])
    m = re.search(r'<pre id="skinfit-state" hidden="">(.*?)</pre>', dom, re.S)
    if m is None:
        print(dom[-3000:])
        return None
    st = json.loads(html.unescape(m.group(1)))
    # A rig with helpers: what the range-of-motion player showed (motion.js).
    m = re.search(r'<pre id="skinfit-motion-state" hidden="">(.*?)</pre>', dom, re.S)
    st["motion_state"] = json.loads(html.unescape(m.group(1))) if m else None
    return st


def firefox_state(binary, url):
    """Firefox (not headless: its headless mode has no WebGL) on a virtual X
    display; the page's #selftest state from its console on stdout."""
    profile = tempfile.mkdtemp(prefix="skinfit_firefox_")
    with open(os.path.join(profile, "user.js"), "w") as f:
        for pref in ('"devtools.console.stdout.content", true', '"browser.shell.checkDefaultBrowser", false',
                     '"browser.startup.homepage_override.mstone", "ignore"', '"startup.homepage_welcome_url", ""',
                     '"datareporting.policy.dataSubmissionEnabled", false', '"app.update.enabled", false'):
            f.write("user_pref(%s);\n" % pref)
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 %dx%dx24" % WINDOW, binary, "--profile", profile, "--no-remote",
           "--new-instance", "--width", str(WINDOW[0]), "--height", str(WINDOW[1]), url]
    print("+", " ".join(cmd), flush=True)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    timer = threading.Timer(180, lambda: os.killpg(proc.pid, signal.SIGKILL))
    timer.start()
    state, tail = None, []
    try:
        for line in proc.stdout:
            if "skinfit-state " in line:
                # console.log: "skinfit-state {...}", the message as a JSON string.
                quoted = line[line.index('"skinfit-state '):].strip()
                state = json.loads(json.loads(quoted).split("skinfit-state ", 1)[1])
                break
            tail = (tail + [line])[-20:]
    finally:
        timer.cancel()
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        proc.wait()
        shutil.rmtree(profile, ignore_errors=True)
    if state is None:
        print("".join(tail))
    return state


# ---- a PNG reader (8-bit RGB / RGBA, not interlaced: what Chromium writes) ----

def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path + ": not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, (path, depth, ctype, interlace)
            channels = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return width, height, channels, rows


def view_features(path, rect, grid=4):
    """Share of non-background pixels in the 3D view and in each cell of a
    grid x grid split, and each cell's dominant hue (12 bins) among its
    saturated pixels."""
    width, height, ch, rows = read_png(path)
    x0, y0 = int(rect["x"]) + 2, int(rect["y"]) + 2
    x1, y1 = min(width, int(rect["x"] + rect["width"]) - 2), min(height, int(rect["y"] + rect["height"]) - 2)
    bg = tuple(rows[y0][x0 * ch:x0 * ch + 3])
    cells = [[0, 0, [0] * 12] for _ in range(grid * grid)]
    covered = total = 0
    for y in range(y0, y1, 2):
        row = rows[y]
        gy = min(grid - 1, (y - y0) * grid // (y1 - y0))
        for x in range(x0, x1, 2):
            r, g, b = row[x * ch], row[x * ch + 1], row[x * ch + 2]
            cell = cells[gy * grid + min(grid - 1, (x - x0) * grid // (x1 - x0))]
            cell[1] += 1
            total += 1
            if max(abs(r - bg[0]), abs(g - bg[1]), abs(b - bg[2])) <= 24:
                continue
            covered += 1
            cell[0] += 1
            h, s, v = colorsys.rgb_to_hsv(r / 255, g / 255, b / 255)
            if s > 0.35 and v > 0.2:
                cell[2][int(h * 12) % 12] += 1
    return {"coverage": covered / total,
            "cells": [{"coverage": c[0] / max(1, c[1]),
                       "hue": max(range(12), key=lambda i: c[2][i]) if sum(c[2]) else None} for c in cells]}


# ---- the heatmap's COLOR_0 and the targets ----

def glb_colors(path):
    data = open(path, "rb").read()
    n = struct.unpack("<I", data[12:16])[0]
    gltf = json.loads(data[20:20 + n])
    binary = data[20 + n + 8:]
    out = []
    for node in gltf["nodes"]:
        if "skin" not in node or "mesh" not in node:
            continue
        for prim in gltf["meshes"][node["mesh"]]["primitives"]:
            acc = gltf["accessors"][prim["attributes"]["COLOR_0"]]
            assert acc["componentType"] == 5126 and acc["type"] in ("VEC3", "VEC4"), acc
            comps = 3 if acc["type"] == "VEC3" else 4
            view = gltf["bufferViews"][acc["bufferView"]]
            start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            stride = view.get("byteStride", 4 * comps)
            for i in range(acc["count"]):
                out.append(struct.unpack_from("<3f", binary, start + i * stride))
        break
    return out


def obj_positions(path):
    return [tuple(float(t) for t in line.split()[1:4]) for line in open(path) if line.startswith("v ")]


def ramp(t):
    stops = [(0, 0, 1), (0, 1, 1), (0, 1, 0), (1, 1, 0), (1, 0, 0)]
    t = min(1.0, max(0.0, t)) if t == t else 0.0
    x = t * 4
    i = min(3, int(x))
    f = x - i
    return tuple((1 - f) * stops[i][c] + f * stops[i + 1][c] for c in range(3))


def page_data(page):
    text = open(page, encoding="utf-8").read()
    m = re.search(r'<script type="application/json" id="skinfit-data">(.*?)</script>', text, re.S)
    return json.loads(m.group(1))


def check_state(browser, st, report, data, work, check_outer):
    """The page's #selftest state against the report, the heatmap and the
    OBJ targets."""
    rest, picked = st["rest"], st["picked"]

    def check(ok, what):
        check_outer(ok, browser + ": " + what)

    print("%s: page ready after %.0f ms (script %.0f ms), three.js %s, webgl %s" %
          (browser, st["ready_ms"], st["script_ms"], rest["three"], rest["webgl"]))
    check(rest["webgl"] and rest["error"] is None, "WebGL ran (%s)" % rest["error"])
    V = report["summary"]["vertices"]
    check(rest["vertices"] == V == 3273, "the mesh has the rig's %d vertices (page: %d)" % (V, rest["vertices"]))
    check(rest["triangles"] > 0, "the mesh has triangles (%d)" % rest["triangles"])

    # Rest view: the heatmap's colours.
    heat = glb_colors(os.path.join(work, "cesium_heatmap.glb"))
    check(len(heat) == V, "the heatmap has %d colours" % len(heat))
    worst = max(max(abs(a - b) for a, b in zip(s["color"], heat[s["vertex"]])) for s in rest["sample"])
    check(len(rest["sample"]) >= 32 and worst <= 1e-5,
          "rest view: %d sampled colours equal the heatmap's COLOR_0 (largest difference %.2g)" %
          (len(rest["sample"]), worst))
    check(len({tuple(round(c, 3) for c in s["color"]) for s in rest["sample"]}) > 8,
          "rest view: the sampled colours vary")

    # The picker, on the first held-out example.
    held = [p["name"] for p in report["fitted"]["holdout"]["per_example"]]
    first = next(e for e in data["examples"] if e["holdout"])["name"]
    check(picked["example"] >= 0 and picked["holdout"] is True and picked["example_name"] == first == held[0],
          "the picker switched to held-out example %s (page: %s, held out %s)" %
          (first, picked["example_name"], picked["holdout"]))
    check(sum("[held out]" in o for o in st["options"]) == len(held) and len(st["options"]) == 31,
          "the picker lists 30 examples and the rest pose, %d marked held out" % len(held))
    step = max(data["targets"]["step"])
    quant = math.sqrt(3) / 2 * step
    bound = quant + 1e-6 * data["diagonal"]
    want = report["fitted"]["holdout"]["per_example"][0]["rmse"]
    check(abs(picked["example_rmse"] - want) <= bound,
          "its rmse %.9g is the report's %.9g to %.2g (bound %.2g: 16-bit targets, float32 skinning)" %
          (picked["example_rmse"], want, abs(picked["example_rmse"] - want), bound))
    target = obj_positions(os.path.join(work, "set", "targets", first + ".obj"))
    sat = data["saturation"]
    worst = 0
    for s in picked["sample"]:
        err = math.dist(s["position"], target[s["vertex"]])
        worst = max(worst, max(abs(a - b) for a, b in zip(s["color"], ramp(err / sat))))
    cbound = 4 / sat * bound + 1e-6
    check(worst <= cbound, "its colours are the ramp of the distance to %s.obj (largest difference %.2g, bound %.2g)" %
          (first, worst, cbound))
    if st["dominant"]:
        d = st["dominant"]["sample"]
        joints = {s["joint"] for s in d}
        colours = {tuple(round(c, 4) for c in s["color"]) for s in d}
        check(len(joints) > 3 and len(colours) == len(joints),
              "dominant joint: one colour per joint (%d joints, %d colours)" % (len(joints), len(colours)))
    o = st["orbit"]
    check(o is not None and o["turned_by"] > 0.1 * o["distance_before"] and
          abs(o["distance_after_turn"] - o["distance_before"]) <= 1e-6 * o["distance_before"] and
          abs(o["distance_after_wheel"] / o["distance_before"] - math.exp(0.2)) <= 1e-6,
          "a drag turns the camera about the centre, the wheel zooms by exp(0.2): %s" % o)
    b = st.get("base")
    bwant = report["baseline_input_weights"]["holdout"]["per_example"][0]["rmse"]
    check(b is not None and b["deformer"] == "base" and b["example_name"] == first and
          abs(b["example_rmse"] - bwant) <= bound,
          "skinned with CesiumMan's own weights, the page's rmse %.9g is the report's input-weights %.9g (bound %.2g)"
          % (b["example_rmse"] if b else float("nan"), bwant, bound))
    ins = o["inspected"] if o else None
    if ins:
        d = math.dist(ins["position"], target[ins["vertex"]])
        wsum = sum(w for _, w in ins["influences"])
        check(ins["example"] == picked["example"] and abs(ins["value"] - d) <= bound and abs(wsum - 1) <= 1e-6 and
              all(n in data["joints"] for n, _ in ins["influences"]),
              "a click on the mesh shows vertex %d: its error %.6g (distance to the OBJ target %.6g), influences %s" %
              (ins["vertex"], ins["value"], d, ins["influences"]))
    else:
        check(False, "a click on the mesh shows a vertex")
    for sec in ("summary", "warnings", "per-example", "curves"):
        check(sec in st["sections"], "the page has its %s section" % sec)
    check(st["charts"] >= 4, "the page draws %d charts (per-example rmse, input vs fitted, smoothness, prior)" %
          st["charts"])



def check_helpers_and_mwe(args, work, check):
    """A fit with helper bones and MWE: the page skins with the helpers'
    matrices and with the MWE coefficients, and gets the report's rmse."""
    page = os.path.join(work, "helpers_mwe.html")
    run([args.skinfit, "fit", os.path.join(work, "set", "manifest.json"), "--out", os.path.join(work, "hm.glb"),
         "--report", os.path.join(work, "hm.json"), "--helpers", "auto", "--mode", "mwe", "--html", page, "-q"])
    report = json.load(open(os.path.join(work, "hm.json")))
    data = page_data(page)
    st = chromium_state(args.chromium, page)
    check(st is not None, "helpers + MWE: the page wrote its state")
    if st is None:
        return
    helpers = report["helpers"]["fitted"]
    bound = math.sqrt(3) / 2 * max(data["targets"]["step"]) + 1e-6 * data["diagonal"]
    lbs_want = report["fitted"]["holdout"]["per_example"][0]["rmse"]
    mwe_want = report["fitted_mwe"]["holdout"]["per_example"][0]["rmse"]
    got = st["picked"]["example_rmse"]
    check(len(helpers) >= 1 and all(h["name"] in data["joints"] for h in helpers) and abs(got - lbs_want) <= bound,
          "helpers + MWE: with %d helper bones the page's LBS rmse %.9g is the report's %.9g (bound %.2g)" %
          (len(helpers), got, lbs_want, bound))
    got = st["mwe"]["example_rmse"] if st["mwe"] else float("nan")
    check(st["mwe"] is not None and st["mwe"]["deformer"] == "mwe" and abs(got - mwe_want) <= bound,
          "helpers + MWE: the page's MWE rmse %.9g is the report's %.9g (bound %.2g)" % (got, mwe_want, bound))
    check("helpers" in st["sections"] and st["charts"] >= 5 and "mwe_error" in st["colour_modes"],
          "helpers + MWE: the helpers section, the MWE curve (%d charts) and the MWE colour mode" % st["charts"])
    check_motion(args, work, os.path.join(work, "hm.glb"), data, st.get("motion_state"), len(helpers), check)


def check_decompose_page(args, work, check):
    """A decomposition's page (--bones auto on a sequence without held-out
    frames) shows its own summary rows (bones and how they were chosen,
    iterations; not a fit's "vertices solved") and the curves its choices came
    from: the bone-count curve, one point per count tried, and the error per
    iteration, one point per iteration of the report."""
    m = json.load(open(os.path.join(work, "set", "manifest.json")))
    seq = {"skinfit_sequence": 1, "rest": os.path.join(args.fixtures, "gltf", "CesiumMan.glb"), "fps": 24,
           "frames": [{"name": e["name"], "target": os.path.join(work, "set", e["target"])} for e in m["examples"]]}
    path = os.path.join(work, "sequence.json")
    json.dump(seq, open(path, "w"))
    page = os.path.join(work, "decompose.html")
    run([args.skinfit, "decompose", path, "--bones", "auto", "--max-bones", "8", "--out",
         os.path.join(work, "decomposed.glb"), "--report", os.path.join(work, "decomposed.json"), "--html", page, "-q"])
    report = json.load(open(os.path.join(work, "decomposed.json")))
    st = chromium_state(args.chromium, page)
    check(st is not None, "decompose: the page wrote its state")
    if st is None:
        return
    facts = dict((k, v) for k, v in st["facts"])
    summary = report["summary"]
    check(facts.get("bones") == "%d (%s)" % (summary["bones"], summary["bones_rule"]) and
          facts.get("iterations") == "%d (best %d)" % (summary["iterations"], summary["best_iteration"]) and
          "vertices solved" not in facts and "eligible joints" not in facts,
          "decompose: the summary shows the bones (%s) and iterations (%s), no fit-only rows: %s" %
          (facts.get("bones"), facts.get("iterations"), sorted(facts)))
    charts = [(c["title"], c["points"]) for c in st["chart_list"]]
    bone = [p for t, p in charts if t.startswith("bone count")]
    its = [p for t, p in charts if t.startswith("decomposition, per iteration")]
    n_bones, n_its = len(report["bone_curve"]), len(report["iterations"])
    check(bone == [[n_bones, n_bones]] and its == [[n_its]],
          "decompose: the bone-count curve (%d counts tried: held-out and training rmse) and the per-iteration error "
          "(%d iterations) are drawn with every point: %s" % (n_bones, n_its, charts))
    check(len(report["bone_curve"]) >= 3 and report["bone_validation_frames"] > 0,
          "decompose: the choice tried %d counts on %d held-out frames" %
          (len(report["bone_curve"]), report["bone_validation_frames"]))


def obj_at(args, rig, seconds, out):
    run([args.skinfit, "pose", "-q", "--rig", rig, "--clip", "rom", "--times", repr(seconds), "--out", out])
    return obj_positions(out)


def check_motion(args, work, fitted, data, motion, helper_count, check):
    """The page plays the rig's range of motion (skinfit rom's frames, which no
    fit saw) with its helpers driven by helpers.js: at the 4 frames where the
    helpers move the skin most, its vertices are where skinfit puts them
    (`rom`, `helpers-bake` of that clip, `pose`), to float32."""
    check(motion is not None and motion["helpers"] == helper_count and motion["frames"] == data["motion"]["frames"],
          "helpers: the page has the range of motion (%s frames) and drives its %d helpers" %
          (motion and motion["frames"], helper_count))
    if motion is None:
        return
    rom, baked = os.path.join(work, "hm_rom.glb"), os.path.join(work, "hm_baked.glb")
    run([args.skinfit, "rom", "-q", "--rig", fitted, "--out", rom])
    run([args.skinfit, "helpers-bake", "-q", "--rig", fitted, "--anim", rom, "--out", baked])
    fps = json.load(open(os.path.splitext(rom)[0] + ".json"))["fps"]
    worst, moved = 0.0, []
    for shown in motion["shown"]:
        ours = obj_at(args, baked, shown["frame"] / fps, os.path.join(work, "hm_frame.obj"))
        for s in shown["sample"]:
            worst = max(worst, max(abs(a - b) for a, b in zip(ours[s["vertex"]], s["position"])))
        moved.append(shown["helpers_move_skin_by"] / data["diagonal"])
    check(len(motion["shown"]) == 4 and min(moved) > 0.005,
          "helpers: on the frames shown the helpers move the skin by %s of the diagonal (over 0.005)" %
          ", ".join("%.3g" % m for m in moved))
    check(worst <= 1e-6 * data["diagonal"],
          "helpers: the page's range of motion (frames %s) is skinfit's to %.3g (bound %.3g, 1e-6 of the diagonal)" %
          ([s["frame"] for s in motion["shown"]], worst, 1e-6 * data["diagonal"]))


def main():
    ap = argparse.ArgumentParser()
    for a in ("--skinfit", "--chromium", "--fixtures", "--work", "--reference", "--artifacts"):
        ap.add_argument(a, required=True)
    ap.add_argument("--write-reference", action="store_true")
    ap.add_argument("--firefox", help="also open the page in this Firefox (on a virtual X display: xvfb-run)")
    args = ap.parse_args()
    if os.environ.get("SKINFIT_MISSING_FIREFOX") == "1":
        print("browser_test: firefox-esr or xvfb-run is missing where every tool is required (SKINFIT_REQUIRE_TOOLS=1)")
        sys.exit(1)
    work = args.work
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.makedirs(args.artifacts, exist_ok=True)
    run([args.skinfit, "synth", "--rig", os.path.join(args.fixtures, "gltf", "CesiumMan.glb"), "--clip", "0",
         "--count", "30", "--deform", "dqs", "--out", os.path.join(work, "set"), "--quiet"])
    page = os.path.join(work, "cesium_report.html")
    fit = run([args.skinfit, "fit", os.path.join(work, "set", "manifest.json"), "--out",
               os.path.join(work, "cesium_fitted.glb"), "--report", os.path.join(work, "cesium_report.json"),
               "--heatmap", os.path.join(work, "cesium_heatmap.glb"), "--html", page, "-q"])
    assert "report page: " + os.path.abspath(page) in fit.stdout, fit.stdout
    report = json.load(open(os.path.join(work, "cesium_report.json")))
    data = page_data(page)
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            failures.append(what)

    st = chromium_state(args.chromium, page)
    check(st is not None, "the page wrote its state")
    if st is None:
        return 1
    check_state("chromium", st, report, data, work, check)
    if args.firefox:
        fst = firefox_state(args.firefox, "file://" + os.path.abspath(page) + "#selftest")
        check(fst is not None, "firefox: the page wrote its state")
        if fst is not None:
            check_state("firefox", fst, report, data, work, check)
            check(fst["picked"]["example_rmse"] == st["picked"]["example_rmse"] or
                  abs(fst["picked"]["example_rmse"] - st["picked"]["example_rmse"]) <= 1e-12,
                  "firefox and chromium compute the same rmse (%.12g, %.12g)" %
                  (fst["picked"]["example_rmse"], st["picked"]["example_rmse"]))
    check_helpers_and_mwe(args, work, check)
    check_decompose_page(args, work, check)
    rest = st["rest"]

    # The default view, against the reference image.
    shot = os.path.join(args.artifacts, "cesium_report.png")
    chromium(args.chromium, "file://" + os.path.abspath(page), ["--screenshot=" + shot])
    got = view_features(shot, rest["canvas"])
    if args.write_reference:
        shutil.copy(shot, args.reference)
        print("wrote the reference", args.reference)
    ref = view_features(args.reference, rest["canvas"])
    print("screenshot: figure covers %.3f of the view (reference %.3f)" % (got["coverage"], ref["coverage"]))
    check(ref["coverage"] > 0.02 and abs(got["coverage"] - ref["coverage"]) <= 0.3 * ref["coverage"],
          "the figure covers %.3f of the view, the reference %.3f (within 30%%)" % (got["coverage"], ref["coverage"]))
    compared = bad = 0
    for g, r in zip(got["cells"], ref["cells"]):
        if abs(g["coverage"] - r["coverage"]) > 0.15:
            bad += 1
        if g["coverage"] > 0.05 and r["coverage"] > 0.05 and r["hue"] is not None:
            compared += 1
            if g["hue"] is None or min((g["hue"] - r["hue"]) % 12, (r["hue"] - g["hue"]) % 12) > 1:
                bad += 1
    check(compared >= 2 and bad == 0, "each part of the view: coverage within 0.15 and the same dominant hue "
          "(+-30 degrees) as the reference (%d parts compared, %d differ)" % (compared, bad))
    if failures:
        print("%d checks failed" % len(failures))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
