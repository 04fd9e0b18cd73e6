"""Does the service prepare a single scan the way training saw it?

A synthetic spinning sweep is prepared twice: as the town generator prepares its submaps
(centred on the vehicle's position, ground height as z = 0, a 25 m crop radius, 150 RANSAC
iterations; the service's 1024-point minimum, as ``--single-scan`` towns have it) and as the
service prepares a raw upload (the sensor frame, the model manifest's ``preprocess`` block: a
50 m x 50 m x 25 m crop box, 500 RANSAC iterations). Both go through the model. The descriptor
distance between the two preparations of one sweep is set against the same preparation with
another sampling seed (the control), the sweep one scan (3 m) later, and other places.

    python -m bench.learning.preprocess_gap --onnx service/model/demo/model.onnx --sweeps 24
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np


def sweeps(
    seed: int, size: str, sensor: str, count: int, every: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` sweeps of run 0, ``every`` scans apart -> (points in the sensor frame (M, 3),
    the same points around the vehicle's ground point (M, 3))."""
    from model_export.synth.generate import _run_context, _scan, get_town, sensor_setup

    params, step = sensor_setup(size, sensor)
    trav, _, _, _ = _run_context(seed, size, 0, sensor)
    town = get_town(seed, size)
    out = []
    for i in range(count):
        k = 5 + i * every
        pts, _ = _scan(seed, size, 0, k, sensor)
        xy, _ = trav.at(np.array([k * step]))
        z0 = float(town.ground.height(xy[0, 0], xy[0, 1]))
        ground = np.array([xy[0, 0], xy[0, 1], z0], np.float32)
        sensor_at = ground + np.array([0, 0, params.mount_height_m], np.float32)
        out.append((pts - sensor_at, pts - ground))
    return out


def main(argv: list[str] | None = None) -> None:
    from model_export.synth.generate import _prepare
    from service.factory import manifest_preprocess
    from service.model.engine import Engine
    from service.model.manifest import load_manifest
    from service.pointcloud.preprocess import PreprocessParams, preprocess

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--onnx", type=Path, default=Path("service/model/demo/model.onnx"))
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--size", default="compact")
    ap.add_argument("--sensor", default="spinning")
    ap.add_argument("--sweeps", type=int, default=24)
    ap.add_argument("--every", type=int, default=10, help="scans between the sweeps compared")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)

    engine = Engine(args.onnx, threads=args.threads)
    service = PreprocessParams(**manifest_preprocess(load_manifest(args.onnx, check_sha=False)))
    train_side, service_side, next_side, reseeded, circle = [], [], [], [], []
    service_circle = replace(service, crop_box_m=None, crop_radius_m=25.0)
    pairs = sweeps(args.seed, args.size, args.sensor, args.sweeps, args.every)
    for i, (sensor_frame, ground_frame) in enumerate(pairs):
        train_side.append(_prepare(ground_frame, i, 25.0, service.min_points)[0])
        service_side.append(preprocess(sensor_frame, service, seed=i).points)
        circle.append(preprocess(sensor_frame, service_circle, seed=i).points)
        # the control: the training preparation again, another sampling seed
        reseeded.append(_prepare(ground_frame, i + 1000, 25.0, service.min_points)[0])
    # the sweep one scan later (3 m on), prepared as in training
    from model_export.synth.generate import _run_context, _scan, get_town, sensor_setup

    _, step = sensor_setup(args.size, args.sensor)
    trav, _, _, _ = _run_context(args.seed, args.size, 0, args.sensor)
    town = get_town(args.seed, args.size)
    for i in range(args.sweeps):
        k = 6 + i * args.every
        pts, _ = _scan(args.seed, args.size, 0, k, args.sensor)
        xy, _ = trav.at(np.array([k * step]))
        ground = np.array([xy[0, 0], xy[0, 1], town.ground.height(xy[0, 0], xy[0, 1])], np.float32)
        next_side.append(_prepare(pts - ground, i, 25.0, service.min_points)[0])
    a = engine.embed(np.stack(train_side)).descriptors.astype(np.float64)
    b = engine.embed(np.stack(service_side)).descriptors.astype(np.float64)
    c = engine.embed(np.stack(next_side)).descriptors.astype(np.float64)
    d = engine.embed(np.stack(reseeded)).descriptors.astype(np.float64)
    e = engine.embed(np.stack(circle)).descriptors.astype(np.float64)
    same = np.linalg.norm(a - b, axis=1)
    step_on = np.linalg.norm(a - c, axis=1)
    others = np.linalg.norm(a[:, None] - a[None], axis=2)
    np.fill_diagonal(others, np.inf)
    nearest_other = others.min(axis=1)
    finite = others[np.isfinite(others)]
    res = {
        "command": "python -m bench.learning.preprocess_gap " + " ".join(args.argv),
        "sweeps": args.sweeps,
        "sensor": args.sensor,
        "seed": args.seed,
        "two_preparations_of_one_sweep": {"median": float(np.median(same)),
                                          "max": float(same.max())},
        "service_with_the_training_crop_circle": {
            "median": float(np.median(np.linalg.norm(a - e, axis=1)))
        },
        "one_preparation_two_sampling_seeds": {
            "median": float(np.median(np.linalg.norm(a - d, axis=1)))
        },
        "the_next_sweep_3m_on": {"median": float(np.median(step_on))},
        "nearest_other_place": {"median": float(np.median(nearest_other))},
        "other_places": {"median": float(np.median(finite))},
        "one_sweep_closer_than_the_next": int((same < step_on).sum()),
        "one_sweep_closer_than_any_other_place": int((same < nearest_other).sum()),
    }  # fmt: skip
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
