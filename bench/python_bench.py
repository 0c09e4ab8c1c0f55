"""Overhead of the Python module over the library it calls (run it, it is not a test):

    PYTHONPATH=build/python python3 bench/python_bench.py

skin(): 100k vertices, 4 influences, 64 joints, double precision; compare the
ns/vertex with `./build/bench/bench --benchmark_filter=LbsReferenceDouble/4`
(the same evaluator in C++ with no arrays to copy). fit(): CesiumMan with 100
examples as arrays; the overhead is the wall time minus the time the library's
stages report (report["timings_seconds"]), i.e. converting arrays, building the
inputs and the report dict.
"""
import os
import time

import numpy as np

import skinfit


def best_of(n, fn):
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    rng = np.random.default_rng(1)
    v, k, j = 100000, 4, 64
    rest = rng.uniform(-10, 10, size=(v, 3))
    joints = rng.integers(0, j, size=(v, k)).astype(np.int32)
    weights = rng.uniform(0.1, 1, size=(v, k))
    weights /= weights.sum(axis=1, keepdims=True)
    matrices = np.tile(np.eye(4), (j, 1, 1))
    rig = {"rest": rest, "joints": joints, "weights": weights}
    t = best_of(20, lambda: skinfit.skin(rig, matrices))
    copy = best_of(20, lambda: (np.ascontiguousarray(rest).copy(), joints.copy(), weights.copy(), rest.copy()))
    print("skin(): %.2f ms for %d vertices, %.2f ns/vertex (copying the arrays in and out alone: %.2f ms)"
          % (1e3 * t, v, 1e9 * t / v, 1e3 * copy))

    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    cesium = skinfit.load_rig(os.path.join(root, "fixtures", "gltf", "CesiumMan.glb"))
    times = np.linspace(0, 2, 100, endpoint=False)
    poses = np.array([skinfit.pose(cesium, clip=0, time=x) for x in times])
    targets = np.array([skinfit.skin(cesium, g, deformer="dqs") for g in poses])
    wall = time.perf_counter()
    result = skinfit.fit(cesium, poses, targets, poses_are="global", holdout=range(4, 100, 5), threads=2)
    wall = time.perf_counter() - wall
    stages = sum(result.report["timings_seconds"].values())
    print("fit(): %.3f s wall, %.3f s in the library's stages: overhead %.3f s (%.1f%%) for %d examples of %d vertices"
          % (wall, stages, wall - stages, 100 * (wall - stages) / wall, len(times), cesium.rest_positions.shape[0]))


main()
