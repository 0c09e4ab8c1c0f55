"""The skinfit Python module (python/skinfit_python.cc), with pytest.

Run by ctest (label "python") with PYTHONPATH pointing at the built module,
SKINFIT_BINARY at the command line and SKINFIT_FIXTURES at fixtures/.
"""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

import skinfit

FIXTURES = os.environ.get("SKINFIT_FIXTURES", os.path.join(os.path.dirname(__file__), "..", "..", "fixtures"))
BINARY = os.environ.get("SKINFIT_BINARY", "skinfit")


def fixture(name):
    return os.path.join(FIXTURES, name)


def run(*args):
    p = subprocess.run([BINARY] + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    return p


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_transforms(rng, n):
    m = np.tile(np.eye(4), (n, 1, 1))
    for j in range(n):
        m[j, :3, :3] = random_rotation(rng)
        m[j, :3, 3] = rng.normal(size=3)
    return m


def test_skin_equals_a_numpy_lbs_on_random_data():
    rng = np.random.default_rng(7)
    v, j, k = 200, 6, 3
    rest = rng.normal(size=(v, 3))
    joints = np.stack([rng.choice(j, size=k, replace=False) for _ in range(v)]).astype(np.int32)
    weights = rng.random((v, k))
    weights /= weights.sum(axis=1, keepdims=True)
    inverse_binds = random_transforms(rng, j)
    matrices = random_transforms(rng, j)
    got = skinfit.skin({"rest": rest, "joints": joints, "weights": weights, "inverse_binds": inverse_binds}, matrices,
                       space="global")
    skinning = matrices @ inverse_binds
    homogeneous = np.concatenate([rest, np.ones((v, 1))], axis=1)
    expected = np.zeros((v, 3))
    for s in range(k):
        expected += weights[:, s:s + 1] * np.einsum("vij,vj->vi", skinning[joints[:, s]], homogeneous)[:, :3]
    assert got.shape == (v, 3) and got.dtype == np.float64
    assert np.abs(got - expected).max() < 1e-12


def test_pose_and_skin_match_the_command_line(tmp_path):
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    assert rig.rest_positions.shape == (3273, 3)
    assert rig.joints.shape == rig.weights.shape == (3273, 4)
    assert rig.inverse_binds.shape == (len(rig.joint_names), 4, 4)
    assert np.allclose(rig.weights.sum(axis=1), 1)
    posed = skinfit.skin(rig, skinfit.pose(rig, clip=0, time=0.75))
    out = tmp_path / "posed.obj"
    run("pose", "--rig", fixture("gltf/CesiumMan.glb"), "--times", "0.75", "--out", str(out), "-q")
    cli = np.array([[float(x) for x in line.split()[1:4]] for line in open(out) if line.startswith("v ")])
    assert np.abs(posed - cli).max() < 1e-6  # the OBJ keeps 9 digits
    dqs = skinfit.skin(rig, skinfit.pose(rig, clip=0, time=0.75), deformer="dqs")
    assert 1e-4 < np.abs(dqs - posed).max() < 0.1  # another deformer, the same pose
    # pose(), skin() and fit() take local matrices by default; global ones are
    # the product down the hierarchy (numpy's, not the module's).
    local = skinfit.pose(rig, clip=0, time=0.75)
    glob = skinfit.pose(rig, clip=0, time=0.75, space="global")
    parents = rig.parents
    expected = local.copy()
    for j in range(len(parents)):
        if parents[j] >= 0:
            expected[j] = expected[parents[j]] @ local[j]
    assert np.abs(glob - expected).max() < 1e-12
    assert np.abs(skinfit.skin(rig, glob, space="global") - posed).max() < 1e-12
    with pytest.raises(skinfit.BadInput, match="space: expected 'local' or 'global', got 'world'"):
        skinfit.pose(rig, clip=0, space="world")


@pytest.fixture(scope="module")
def synth_set(tmp_path_factory):
    folder = tmp_path_factory.mktemp("set") / "set"
    run("synth", "-q", "--rig", fixture("gltf/CesiumMan.glb"), "--clip", "0", "--count", "20", "--deform", "dqs",
        "--out", str(folder))
    return folder


def test_fit_on_arrays_equals_the_command_line(synth_set, tmp_path):
    manifest = str(synth_set / "manifest.json")
    report = tmp_path / "cli.json"
    run("fit", "-q", manifest, "--out", str(tmp_path / "cli.glb"), "--report", str(report))
    cli = json.load(open(report))
    ex = skinfit.load_manifest(manifest)
    assert ex.targets.shape == (20, 3273, 3) and ex.poses.shape == (20, len(ex.rig.joint_names), 4, 4)
    result = skinfit.fit(ex.rig, ex.poses, ex.targets, holdout=ex.holdout, names=ex.names)
    from_manifest = skinfit.fit_manifest(manifest)
    # The manifest's path reads what the command line reads; the arrays'
    # local matrices are decomposed back into rotations and translations,
    # rounded at 1e-16, which the fit's choices carry to about 1e-12.
    for r, tolerance in ((result, 1e-10), (from_manifest, 1e-13)):
        for section in ("training", "holdout"):
            for key in ("erms", "rmse", "max_error"):
                a, b = r.report["fitted"][section][key], cli["fitted"][section][key]
                assert abs(a - b) <= tolerance * abs(b), (section, key, a, b)
        assert r.report["options"]["smoothness"] == cli["options"]["smoothness"]
    cli_rig = skinfit.load_rig(str(tmp_path / "cli.glb"))
    assert np.array_equal(from_manifest.joints, cli_rig.joints)
    assert np.abs(from_manifest.weights - cli_rig.weights).max() < 1e-7  # float32 in the file
    # The result writes the same glTF.
    out = tmp_path / "py.glb"
    from_manifest.write_gltf(str(out))
    assert np.abs(skinfit.load_rig(str(out)).weights - from_manifest.weights).max() < 1e-7
    # And the HTML report: the page's data block holds the rig and the report.
    page = tmp_path / "pages" / "py.html"
    page.parent.mkdir()
    from_manifest.write_html(str(page), gltf_path=str(out))
    text = page.read_text(encoding="utf-8")
    start = text.index('id="skinfit-data">') + len('id="skinfit-data">')
    data = json.loads(text[start:text.index("</script>", start)])
    assert data["vertices"] == 3273 and len(data["examples"]) == 20
    assert data["gltf"]["href"] == "../py.glb"
    assert data["report"]["fitted"]["holdout"]["erms"] == from_manifest.report["fitted"]["holdout"]["erms"]
    embedded = tmp_path / "embedded.html"
    from_manifest.write_html(str(embedded))
    assert "data:model/gltf-binary;base64," in embedded.read_text(encoding="utf-8")
    with pytest.raises(ValueError):
        from_manifest.write_html(str(tmp_path / "page.txt"))


def test_global_poses_give_the_local_ones_fit(synth_set):
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    parents = ex.rig.parents
    local = ex.poses
    glob = local.copy()
    for j in range(len(parents)):  # parents come first
        if parents[j] >= 0:
            glob[:, j] = glob[:, parents[j]] @ local[:, j]
    a = skinfit.fit(ex.rig, local, ex.targets, holdout=ex.holdout, smooth=0, prior_strength=0.01)
    b = skinfit.fit(ex.rig, glob, ex.targets, holdout=ex.holdout, smooth=0, prior_strength=0.01, poses_are="global")
    assert abs(a.report["fitted"]["holdout"]["erms"] - b.report["fitted"]["holdout"]["erms"]) < 1e-9


def test_bad_arguments_raise_bad_input_naming_them(synth_set):
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    cases = [
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets[:, :10]), "targets: expected shape (20, 3273, 3), got (20, 10, 3)"),
        (lambda: skinfit.fit(ex.rig, ex.poses[:, :3], ex.targets), "poses: expected shape (n, 21, 4, 4)"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, k=0), "k must be an integer from 1 to 8, got 0"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, max_influences=9),
         "max_influences must be an integer from 1 to 8, got 9"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, k=4.0), "k must be an integer from 1 to 8, got 4.0"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, smooth="lots"), "smooth must be auto or a number >= 0, got 'lots'"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, colour=1), "unknown option 'colour'"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets, holdout=[99]), "holdout: index 99 is not an example"),
        (lambda: skinfit.fit(ex.rig, ex.poses, ex.targets * np.nan), "targets: element 0 is not finite"),
        (lambda: skinfit.load_rig(fixture("gltf/missing.glb")), "missing.glb"),
        (lambda: skinfit.pose(ex.rig, clip="Dance"), "no animation 'Dance'"),
        (lambda: skinfit.skin(ex.rig, skinfit.pose(ex.rig), deformer="mwe"), "deformer: expected 'lbs' or 'dqs'"),
    ]
    for call, message in cases:
        with pytest.raises(skinfit.BadInput) as e:
            call()
        assert message in str(e.value), str(e.value)
        assert isinstance(e.value, ValueError)


def test_progress_reports_stages_and_can_cancel(synth_set):
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    stages = []
    skinfit.fit(ex.rig, ex.poses, ex.targets, holdout=ex.holdout, progress=lambda s, f: stages.append((s, f)))
    assert {"weights"} <= {s for s, _ in stages}
    assert all(0 <= f <= 1 for _, f in stages)
    with pytest.raises(skinfit.Cancelled):
        skinfit.fit(ex.rig, ex.poses, ex.targets, progress=lambda s, f: False)
    with pytest.raises(ZeroDivisionError):  # the callback's own error comes through
        skinfit.fit(ex.rig, ex.poses, ex.targets, progress=lambda s, f: 1 / 0)


def test_ctrl_c_cancels_a_fit(synth_set):
    import functools
    import io
    import signal
    import threading
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))

    def fit(record):
        # Each progress report printed to `record`: print is C code, not
        # Python, so the interrupt can only be taken where the module checks
        # for it (before each report), never inside the callback.
        return skinfit.fit(ex.rig, ex.poses, ex.targets, holdout=ex.holdout, helpers="auto", threads=1,
                           progress=functools.partial(print, file=record))

    whole = io.StringIO()
    fit(whole)  # on one thread the same reports come in the same order every time
    cut = io.StringIO()
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        # Auto placement takes seconds here (2.6 s measured): the interrupt ends it early.
        fit(cut)
    timer.cancel()
    whole, cut = whole.getvalue().splitlines(), cut.getvalue().splitlines()
    # Stopped inside the fit: the cut fit's reports are the first ones of the
    # whole fit's, and fewer (measured: 81 of 193, cut as helper placement
    # began). A fit deaf to Ctrl-C would run on to the end, making every
    # report, and raise KeyboardInterrupt only on its return.
    assert len(cut) < len(whole) and cut == whole[:len(cut)], (len(cut), len(whole), cut[-1:])


@pytest.mark.skipif(shutil.which("blender") is None, reason="blender is not installed")
def test_the_module_runs_inside_blender(tmp_path):
    # Debian's Blender 3.4 runs the system Python 3.11: the same module.
    script = (
        "import skinfit, numpy as np, sys\n"
        "rig = skinfit.load_rig(%r)\n"
        "p = skinfit.skin(rig, skinfit.pose(rig, clip=0, time=0.5))\n"
        "sys.exit(0 if p.shape == (3273, 3) and np.isfinite(p).all() else 3)\n" % fixture("gltf/CesiumMan.glb"))
    env = dict(os.environ)
    p = subprocess.run(["blender", "-b", "--factory-startup", "--python-exit-code", "4", "--python-expr", script],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]


def test_external_uris_need_allow_external_uris(tmp_path):
    # SimpleSkin with its first buffer moved next to, not inside, the asset's folder.
    import base64
    gltf = json.load(open(fixture("gltf/SimpleSkin.gltf")))
    data = gltf["buffers"][0]["uri"].split(",", 1)[1]
    (tmp_path / "outside").mkdir()
    (tmp_path / "asset").mkdir()
    (tmp_path / "outside" / "buf0.bin").write_bytes(base64.b64decode(data))
    gltf["buffers"][0]["uri"] = "../outside/buf0.bin"
    path = str(tmp_path / "asset" / "x.gltf")
    json.dump(gltf, open(path, "w"))
    with pytest.raises(skinfit.BadInput, match=r"buffers\[0\]\.uri '\.\./outside/buf0\.bin' leaves the asset's folder"):
        skinfit.load_rig(path)
    rig = skinfit.load_rig(path, allow_external_uris=True)
    same = skinfit.load_rig(fixture("gltf/SimpleSkin.gltf"))
    assert np.array_equal(rig.rest_positions, same.rest_positions)


def bvh_obj_manifest(tmp_path):
    # A BVH skeleton with an OBJ mesh (no glTF anywhere): the rig of a mocap pipeline.
    bvh = os.path.abspath(fixture("bvh/bvhpython_test_mocapbank.bvh"))
    obj = tmp_path / "rest.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    manifest = {"skinfit_examples": 1, "rig": {"skeleton": bvh, "mesh": str(obj)}, "pose_source": bvh,
                "examples": [{"name": "f%d" % f, "frame": f, "target": str(obj)} for f in range(3)]}
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(manifest))
    return str(path)


def test_a_bvh_and_obj_rig_has_no_clips_and_says_so(tmp_path):
    ex = skinfit.load_manifest(bvh_obj_manifest(tmp_path))
    assert ex.rig.clips == []
    rest = skinfit.pose(ex.rig)  # the rest pose needs no clip
    assert rest.shape == (len(ex.rig.joint_names), 4, 4)
    with pytest.raises(skinfit.BadInput, match="a BVH skeleton with an OBJ mesh: it has no glTF animations"):
        skinfit.pose(ex.rig, clip=0)


def test_bad_arguments_are_bad_input_not_crashes(synth_set, tmp_path):
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    with pytest.raises(skinfit.BadInput, match="time: must be a finite number"):
        skinfit.pose(rig, clip=0, time=float("nan"))
    # A path with a NUL would open the shorter path.
    with pytest.raises(skinfit.BadInput, match="the path holds a NUL character"):
        skinfit.load_rig(fixture("gltf/CesiumMan.glb") + "\0.txt")
    with pytest.raises(skinfit.BadInput, match="the path holds a NUL character"):
        skinfit.load_manifest(str(tmp_path / "m.json") + "\0x")
    # Integers beyond C++'s int are the caller's input.
    with pytest.raises(skinfit.BadInput):
        skinfit.pose(rig, clip=2 ** 40)
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    with pytest.raises(skinfit.BadInput):
        skinfit.fit(ex.rig, ex.poses, ex.targets, k=2 ** 40)
    with pytest.raises(skinfit.BadInput, match="smoothing_passes must be an integer from 0 to 100, got -1"):
        skinfit.fit(ex.rig, ex.poses, ex.targets, smoothing_passes=-1)
    with pytest.raises(skinfit.BadInput, match="the fit would have .* joints .* the limit is 2"):
        skinfit.fit(ex.rig, ex.poses, ex.targets, max_joints=2)


def test_lock_joints_takes_one_name_or_a_list(synth_set):
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    name = ex.rig.joint_names[-1]
    one = skinfit.fit(ex.rig, ex.poses, ex.targets, lock_joints=name, smooth=0, prior_strength=0)
    listed = skinfit.fit(ex.rig, ex.poses, ex.targets, lock_joints=[name], smooth=0, prior_strength=0)
    assert np.array_equal(one.weights, listed.weights)
    locked = ex.rig.joint_names.index(name)
    assert not np.any((one.joints == locked) & (one.weights > 0))
    with pytest.raises(skinfit.BadInput, match="locked joint 'nod' is not a joint of the rig"):
        skinfit.fit(ex.rig, ex.poses, ex.targets, lock_joints="nod")


def test_synth_makes_the_command_lines_set_without_files(synth_set):
    """skinfit.synth() is `skinfit synth` as arrays: the same names, holdout, poses and targets (the OBJ
    files keep 9 digits)."""
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    made = skinfit.synth(rig, clip="0", count=20, deform="dqs")
    ex = skinfit.load_manifest(str(synth_set / "manifest.json"))
    # The loaded set puts training first; the arrays keep the made order.
    assert sorted(made["names"]) == sorted(ex.names)
    order = [made["names"].index(n) for n in ex.names]
    assert sorted(made["names"][i] for i in made["holdout"]) == sorted(ex.names[i] for i in ex.holdout)
    assert len(made["holdout"]) == 4  # every 5th of 20
    assert made["poses"].shape == ex.poses.shape
    assert np.abs(made["poses"][order] - ex.poses).max() < 1e-12
    assert np.abs(made["targets"][order] - ex.targets).max() < 1e-6
    assert made["manifest"]["synth"]["deform"] == "dqs"
    # The known answer of an LBS set is the rig's own skin: its targets are
    # skin() of the poses, and the weights are the rig's.
    lbs = skinfit.synth(rig, random=3, max_angle=30, seed=7, deform="lbs", holdout_every=0)
    assert lbs["holdout"] == []
    for e in range(3):
        assert np.abs(lbs["targets"][e] - skinfit.skin(rig, lbs["poses"][e])).max() < 1e-12
    assert np.array_equal(lbs["truth_weights"], rig.weights)
    # A known helper: the truth has one joint more than the rig.
    twist = skinfit.synth(rig, random=2, deform="twist")
    assert len(twist["truth_joint_names"]) == len(rig.joint_names) + 1 and len(twist["truth_helpers"]) == 1
    with pytest.raises(skinfit.BadInput, match="give exactly one of clip, bvh or random"):
        skinfit.synth(rig, clip="0", random=3)
    with pytest.raises(skinfit.BadInput, match="no animation 'Dance'"):
        skinfit.synth(rig, clip="Dance")


def test_bind_returns_the_command_lines_file(tmp_path):
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    bound = skinfit.bind(rig, max_influences=3)
    out = tmp_path / "bound.glb"
    run("bind", "--rig", fixture("gltf/CesiumMan.glb"), "-k", "3", "--out", str(out), "-q")
    assert bound["gltf"] == out.read_bytes()
    assert bound["weights"].shape == (3273, 3)
    assert np.allclose(bound["weights"].sum(axis=1), 1, atol=1e-9) and (bound["weights"] >= 0).all()
    assert bound["report"]["command"] == "bind" and bound["report"]["options"]["max_influences"] == 3
    with pytest.raises(skinfit.BadInput, match="max_influences must be an integer from 1 to 8, got 9"):
        skinfit.bind(rig, max_influences=9)


def test_rig_on_arrays_returns_the_command_lines_file(tmp_path):
    cesium = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    r = skinfit.rig(cesium.rest_positions, cesium.triangles, template="biped", max_influences=3)
    out = tmp_path / "rig.glb"
    run("rig", fixture("gltf/CesiumMan.glb"), "--template", "biped", "-k", "3", "--out", str(out), "-q")
    assert r["gltf"] == out.read_bytes()
    assert len(r["names"]) == 21 and r["names"][0] == "Hips" and r["parents"][0] == -1
    assert r["positions"].shape == (21, 3) and r["weights"].shape == (3273, 3)
    assert np.allclose(r["weights"].sum(axis=1), 1, atol=1e-9)
    left, right = r["names"].index("Hand_L"), r["names"].index("Hand_R")
    assert r["positions"][left][0] == r["positions"][right][0]  # mirror images across y (CesiumMan: Z up, +X front)
    assert r["report"]["summary"]["frame"] == {"lateral": "+y", "up": "+z", "front": "+x"}
    with pytest.raises(skinfit.BadInput, match="the mesh is not closed: 3 boundary edges in 1 holes"):
        skinfit.rig(np.eye(3, dtype=float).tolist() + [[0, 0, 0]], [[3, 1, 0], [3, 0, 2], [3, 2, 1]])


def lbs_errors(d, rest, frames, names):
    """numpy LBS of a decompose() result per frame: its RMS error against the frame, by name."""
    skinning = d["matrices"] @ d["inverse_binds"][None]
    homo = np.hstack([rest, np.ones((rest.shape[0], 1))])
    err = {}
    for f in range(len(frames)):
        posed = np.einsum("vkab,vb->vka", skinning[f][d["joints"]], homo)[..., :3]
        p = (posed * d["weights"][..., None]).sum(axis=1)
        err[names[f]] = np.sqrt(((p - frames[f]) ** 2).sum(axis=1).mean())
    return err


def test_decompose_on_arrays_plays_its_own_numbers():
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    s = skinfit.synth(rig, clip="0", count=20, holdout_every=5)
    rest = skinfit.skin(rig, skinfit.pose(rig))
    frames = s["targets"]
    d = skinfit.decompose(rest, frames, bones=12, holdout=s["holdout"], triangles=rig.triangles, names=s["names"])
    n = len(d["joint_names"])
    assert n == 13 and d["joint_names"][0] == "root"
    assert d["matrices"].shape == (20, 13, 4, 4) and d["weights"].shape == (3273, 4)
    assert np.allclose(d["weights"].sum(axis=1), 1, atol=1e-9) and (d["weights"] >= 0).all()
    err = lbs_errors(d, rest, frames, s["names"])
    report = d["report"]
    assert report["command"] == "decompose" and report["summary"]["bones"] == 12
    for which in ("training", "holdout"):
        for e in report["fitted"][which]["per_example"]:
            # The report scores the file (float32); the arrays are double precision.
            assert abs(e["rmse"] - err[e["name"]]) < 1e-3 * e["rmse"] + 1e-7
    diag = np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))
    assert max(err.values()) < 2e-3 * diag
    with pytest.raises(skinfit.BadInput, match="bones must be auto or a count from 1 to 256, got 0"):
        skinfit.decompose(rest, frames, bones=0)
    with pytest.raises(skinfit.BadInput, match="frames"):
        skinfit.decompose(rest, frames[:, :10], bones=4)


def test_decompose_skeleton_on_arrays():
    # RiggedFigure's clip, LBS-made; skeleton=True: a hierarchy, its
    # matrices (numpy FK is not needed: they are global) and weights play the
    # frames as the report scores them, and each joint's matrix turns about
    # the joint's rest position as its parent's pivot says (bone lengths kept;
    # the arrays are the file's, float32).
    rig = skinfit.load_rig(fixture("gltf/RiggedFigure.glb"))
    s = skinfit.synth(rig, clip="0", count=20, holdout_every=5)
    rest = skinfit.skin(rig, skinfit.pose(rig))
    frames = s["targets"]
    d = skinfit.decompose(rest, frames, bones=19, skeleton=True, holdout=s["holdout"], triangles=rig.triangles,
                          names=s["names"])
    n = len(d["joint_names"])
    assert n == 19 and d["parents"][0] == -1
    assert all(0 <= p < j for j, p in enumerate(d["parents"]) if j > 0)
    assert d["matrices"].shape == (20, 19, 4, 4) and d["inverse_binds"].shape == (19, 4, 4)
    err = lbs_errors(d, rest, frames, s["names"])
    report = d["report"]
    assert report["command"] == "decompose" and len(report["skeleton"]["joints"]) == 19
    for which in ("training", "holdout"):
        for e in report["fitted"][which]["per_example"]:
            assert abs(e["rmse"] - err[e["name"]]) < 1e-3 * e["rmse"] + 1e-7
    # Bone lengths kept: a child's world position is its parent's matrix applied
    # to the child's rest offset, in every frame.
    rest_at = -d["inverse_binds"][:, :3, 3]
    for j in range(1, n):
        p = d["parents"][j]
        offset = np.append(rest_at[j] - rest_at[p], 0.0)
        moved = d["matrices"][:, p] @ offset + d["matrices"][:, p, :, 3]
        assert np.abs(moved[:, :3] - d["matrices"][:, j, :3, 3]).max() < 1e-6  # the file's float32
    # Near exact, as the flat decomposition (measured 0.0095 and 0.0025 erms).
    assert report["fitted"]["holdout"]["erms"] < 0.02 and report["flat"]["holdout_erms"] < 0.005


def test_decompose_refuses_indices_and_counts_it_cannot_hold():
    rig = skinfit.load_rig(fixture("gltf/CesiumMan.glb"))
    rest = skinfit.skin(rig, skinfit.pose(rig))
    frames = np.stack([rest, rest + 0.01, rest - 0.01])
    tri = rig.triangles.astype(np.int64)
    # int64 2**33 would wrap to vertex 0 as int32; a float index is not cut.
    wrapped = tri.copy()
    wrapped[5, 1] = 2**33
    with pytest.raises(skinfit.BadInput, match=r"triangles: element 16 is 8589934592, not an index from 0 to 3272"):
        skinfit.decompose(rest, frames, bones=2, triangles=wrapped)
    with pytest.raises(skinfit.BadInput, match=r"triangles: element 0 is 1.5, not an index"):
        skinfit.decompose(rest, frames, bones=2, triangles=np.array([[1.5, 2, 3]]))
    with pytest.raises(skinfit.BadInput, match=r"triangles: element 2 is 3273, not an index from 0 to 3272"):
        skinfit.decompose(rest, frames, bones=2, triangles=np.array([[0, 1, 3273]]))
    # Frame names are unique, as the command's are.
    with pytest.raises(skinfit.BadInput, match=r"names: frame 2 is named 'a', as frame 0 is"):
        skinfit.decompose(rest, frames, bones=2, names=["a", "b", "a"])
    # Counts beyond a C++ int are BadInput naming the argument, not TypeError.
    with pytest.raises(skinfit.BadInput, match=r"max_influences must be an integer from 1 to 8, got 8589934592"):
        skinfit.decompose(rest, frames, bones=2, max_influences=2**33)
    with pytest.raises(skinfit.BadInput, match=r"max_iterations must be an integer from 1 to 1000, got 2.5"):
        skinfit.decompose(rest, frames, bones=2, max_iterations=2.5)
    with pytest.raises(skinfit.BadInput, match=r"seed must be an integer from 0 to 4294967295, got -1"):
        skinfit.decompose(rest, frames, bones=2, seed=-1)
    # Whole-number int64 and float triangles that are indices are taken as they are.
    d = skinfit.decompose(rest, frames, bones=2, triangles=tri, max_iterations=3)
    e = skinfit.decompose(rest, frames, bones=2, triangles=tri.astype(np.float64), max_iterations=3)
    assert np.array_equal(d["weights"], e["weights"])
    # skin() on a dict: joint slots are indices too.
    w = skinfit.decompose(rest, frames, bones=2, max_iterations=3)
    arrays = {"rest": rest, "joints": w["joints"].astype(np.float64) + 0.5, "weights": w["weights"]}
    with pytest.raises(skinfit.BadInput, match=r"rig\['joints'\]: element 0 is .*\.5, not an index"):
        skinfit.skin(arrays, w["matrices"][0], space="global")
