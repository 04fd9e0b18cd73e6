"""Spinning multi-beam and push-broom 2D LiDARs simulated by ray casting (Embree via trimesh)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from model_export.synth.world import VEG, Scene

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class LidarParams:
    """Sensor geometry and noise; defaults are a modest 16-beam unit for speed."""

    beams: int = 16
    vfov_deg: tuple[float, float] = (-15.0, 15.0)
    azimuth_step_deg: float = 0.5
    max_range_m: float = 50.0
    min_range_m: float = 1.5
    range_noise_m: float = 0.03
    dropout: float = 0.05  # random lost returns
    leaf_dropout: float = 0.35  # extra loss on vegetation ("leaves")
    leaf_jitter_m: float = 0.12
    mount_height_m: float = 1.8
    # "spinning": a multi-beam unit sweeping 360 degrees per scan. "pushbroom": a 2D scanner
    # (Oxford RobotCar's SICK LMS-151) whose fan lies in the vertical plane across the
    # direction of travel; the car's motion sweeps it through the scene, one line per scan.
    kind: str = "spinning"
    fan_deg: tuple[float, float] = (-45.0, 225.0)  # pushbroom: from the right, over the top
    fan_step_deg: float = 0.5
    pitch_deg: float = 0.0  # pushbroom: fan tilted backwards by this much
    # spinning: metres the vehicle moves during one sweep (8 m/s at 10 Hz: 0.8). Each ray leaves
    # from where the sensor is at its azimuth's time, and its point is reported from the sweep's
    # start pose, as a sensor without motion compensation does (motion skew). 0: a still sweep.
    sweep_motion_m: float = 0.0
    # Sensor faults, drawn afresh for every scan (0: off, and no draw, so old towns keep bytes).
    # beam_dropout (spinning): each beam is silent for the whole sweep with this probability, as
    # a failed laser or one blocked by a roof rack. range_cut: the scan's max range is
    # max_range_m * U(1 - range_cut, 1), as dark or wet surfaces return from less far.
    # dropout_spread: the scan loses dropout + U(0, dropout_spread) of its returns.
    beam_dropout: float = 0.0
    range_cut: float = 0.0
    dropout_spread: float = 0.0


FAULTS = ("beam_dropout", "range_cut", "dropout_spread")
FAULT_LIMITS = {"beam_dropout": 0.75, "range_cut": 0.8, "dropout_spread": 0.5}


def pushbroom_params(**changes: float) -> LidarParams:
    """The push-broom sensor: 270-degree fan at 0.5 degrees (LMS-151), 50 m range, 2 m mount."""
    base = dict(kind="pushbroom", max_range_m=50.0, min_range_m=1.0, mount_height_m=2.0)
    return LidarParams(**{**base, **changes})


def _intersector(mesh: trimesh.Trimesh):
    """Embree intersector when embreex is installed, else trimesh's slow pure-NumPy one."""
    if trimesh.ray.has_embree:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    logger.warning("embreex is not installed: ray casting falls back to the slow NumPy engine")
    from trimesh.ray.ray_triangle import RayMeshIntersector

    return RayMeshIntersector(mesh)


class Lidar:
    """Casts one 360-degree sweep per ``scan`` call against a scene's mesh."""

    def __init__(self, scene: Scene, params: LidarParams = LidarParams()) -> None:
        self.params = params
        self.face_class = scene.face_class
        self._rays = _intersector(scene.mesh)
        if params.kind not in ("spinning", "pushbroom"):
            raise ValueError(f"lidar kind must be spinning or pushbroom, got {params.kind!r}")
        el = np.deg2rad(np.linspace(params.vfov_deg[0], params.vfov_deg[1], params.beams))
        az = np.deg2rad(np.arange(0.0, 360.0, params.azimuth_step_deg))
        self._az_steps = az
        E, A = np.meshgrid(el, az, indexing="ij")
        self._el, self._az = E.ravel(), A.ravel()
        lo, hi = params.fan_deg
        self._fan = np.deg2rad(np.arange(lo, hi + 1e-9, params.fan_step_deg))

    def _directions(self, yaw: float, rng: np.random.Generator) -> NDArray[np.float64]:
        """Unit ray directions (R, 3) of one scan for a vehicle heading ``yaw``."""
        p = self.params
        if p.kind == "spinning":
            az = self._az + yaw + rng.uniform(0, np.deg2rad(p.azimuth_step_deg))
            return np.stack(
                [np.cos(self._el) * np.cos(az), np.cos(self._el) * np.sin(az), np.sin(self._el)],
                1,
            )
        fwd = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        pitch = np.deg2rad(p.pitch_deg)
        up = np.array([0.0, 0.0, 1.0]) * np.cos(pitch) - fwd * np.sin(pitch)
        theta = self._fan + rng.uniform(0, np.deg2rad(p.fan_step_deg))
        return np.cos(theta)[:, None] * right + np.sin(theta)[:, None] * up

    def scan(
        self, origin: NDArray[np.float64], yaw: float, rng: np.random.Generator
    ) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
        """One scan from ``origin`` (3,) -> (world points (M, 3) float32, class ids (M,) uint8).

        Spinning: a 360-degree sweep; pushbroom: one line of the vertical fan."""
        p = self.params
        d = self._directions(yaw, rng)
        o = np.broadcast_to(np.asarray(origin, np.float64), d.shape)
        shift = None
        if p.kind == "spinning" and p.sweep_motion_m:
            # the sweep starts behind the vehicle and turns counter-clockwise: the fraction of
            # the sweep done when each ray fires, times the distance driven meanwhile
            frac = np.mod(np.arctan2(d[:, 1], d[:, 0]) - yaw - np.pi, 2 * np.pi) / (2 * np.pi)
            fwd = np.array([np.cos(yaw), np.sin(yaw), 0.0])
            shift = frac[:, None] * p.sweep_motion_m * fwd
            o = o + shift
        loc, ray, tri = self._rays.intersects_location(o, d, multiple_hits=False)
        if len(loc) == 0:
            return np.zeros((0, 3), np.float32), np.zeros(0, np.uint8)
        order = np.argsort(ray, kind="stable")  # the engine returns hits in no fixed order
        loc, ray, tri = loc[order], ray[order], tri[order]
        rng_m = np.linalg.norm(loc - o[ray], axis=1)
        cls = self.face_class[tri]
        max_range, dropout = p.max_range_m, p.dropout
        if p.range_cut:
            max_range *= 1.0 - rng.uniform(0.0, p.range_cut)
        if p.dropout_spread:
            dropout += rng.uniform(0.0, p.dropout_spread)
        keep = (rng_m >= p.min_range_m) & (rng_m <= max_range)
        keep &= rng.random(len(loc)) >= dropout
        if p.beam_dropout and p.kind == "spinning":
            alive = rng.random(p.beams) >= p.beam_dropout
            keep &= alive[ray // len(self._az_steps)]
        veg = cls == VEG
        keep &= ~(veg & (rng.random(len(loc)) < p.leaf_dropout))
        # range noise along the ray, and leaves flutter
        pts = loc + d[ray] * rng.normal(0.0, p.range_noise_m, len(loc))[:, None]
        pts[veg] += rng.normal(0.0, p.leaf_jitter_m, (int(veg.sum()), 3))
        if shift is not None:
            pts -= shift[ray]  # measured from the moving sensor, reported from the start pose
        return pts[keep].astype(np.float32), cls[keep].astype(np.uint8)
