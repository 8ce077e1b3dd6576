"""Simulator scenario files (YAML), validated strictly into a :class:`Scenario` dataclass tree.

Keys (all SI; distances are along the track in m, times relative to the run start in s)::

    name: leaf-patches
    duration: 60.0                    # s, > 0
    speed: 55.56                      # m/s (>= 0), or instead:
    speed_profile: [[0, 40], [30, 55.56]]   # [t, v] pairs, t increasing; linear in between
    seed: 1                           # one seed for track, sensors, drops (default 0)
    start_time: 1792051200.0          # epoch s of t = 0 (default fixed, so runs are deterministic)
    dt: 0.002                         # s, dynamics step (default 0.002)
    x0: 0.0                           # m, car-body centre's distance at t = 0
    adhesion:
      base: 0.56                      # mu in (0, 1]
      steps: [{at: 1500, mu: 0.072}]  # from distance 'at' on, mu changes (sorted by 'at')
      patches: [{start: 800, length: 120, mu: 0.05}]   # short contamination, overrides steps
    track:
      irregularity: erri_low          # none | erri_low | erri_high
      lateral_step: {at: 300, size: 0.005}   # or null
      band: [3.0, 70.0]               # wavelength band of the synthesised irregularity, m
    contact: {law: polach, condition: wet}   # creep law polach | kalker_she | fastsim; contaminant
                                      # wet | leaves | oil (edge.sim.contact_laws; default polach, wet)
    vehicle_overrides: {wheelset: {conicity: 0.2}}   # deep-merged onto the service config's vehicle
    sensor: {accel_noise_density: 2.0e-3}            # SensorParams fields
    route: {start: [52.0, -1.5], heading: 60.0}      # or polyline: [[lat, lon], ...]
    gnss: {rate: 10, latency: 0.02, outages: [{start: 20, end: 30}]}
    output: {format: log, sample_rate: 200, drop_fraction: 0.0, channel: vcan0}
    faults: [{node: WS3, kind: silent, start: 20, end: 25}]   # silent|stuck|not_available|bias|crc
    config: ../default.yaml           # service config, relative to this file (default: embedded)

Errors (unknown key, wrong type, negative speed, mu outside (0, 1], missing file ...) raise
:class:`~edge.errors.ConfigError` naming the file and the dotted key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from edge.config import EdgeConfig, VehicleParams, deep_merge, from_mapping, load_config, read_yaml
from edge.errors import ConfigError
from edge.paths import SCENARIO_DIR
from edge.sim.sensors import SensorParams

DEFAULT_START_TIME = 1792051200.0  # 2026-10-15 08:00:00 UTC: fixed so that runs are deterministic


def _mu() -> dict[str, Any]:
    return {"metadata": {"min": 0.0, "exclusive_min": True, "max": 1.0}}


def _nonneg() -> dict[str, Any]:
    return {"metadata": {"min": 0.0}}


def _pos() -> dict[str, Any]:
    return {"metadata": {"min": 0.0, "exclusive_min": True}}


@dataclass(frozen=True)
class MuStep:
    at: float = field(**_nonneg())  # m along the track
    mu: float = field(**_mu())


@dataclass(frozen=True)
class MuPatch:
    start: float = field(**_nonneg())  # m
    length: float = field(**_pos())  # m
    mu: float = field(**_mu())


@dataclass(frozen=True)
class AdhesionProfile:
    base: float = field(default=0.56, **_mu())
    steps: list[MuStep] = field(default_factory=list)
    patches: list[MuPatch] = field(default_factory=list)

    def mu_at(self, x: np.ndarray | float) -> np.ndarray:
        """mu at distance ``x`` (m): the base, then the last step at or before x, patches on top."""
        x = np.asarray(x, dtype=float)
        mu = np.full(x.shape, self.base)
        for step in sorted(self.steps, key=lambda s: s.at):
            mu = np.where(x >= step.at, step.mu, mu)
        for patch in self.patches:
            mu = np.where((x >= patch.start) & (x < patch.start + patch.length), patch.mu, mu)
        return mu


@dataclass(frozen=True)
class LateralStepSpec:
    at: float = field(**_nonneg())  # m along the track
    size: float = 0.005  # m (sign = direction, + to the left)


@dataclass(frozen=True)
class TrackSpec:
    irregularity: Literal["none", "erri_low", "erri_high"] = "none"
    lateral_step: LateralStepSpec | None = None
    band: tuple[float, float] = (3.0, 70.0)  # wavelengths, m

    def validate(self) -> None:
        if not 0 < self.band[0] < self.band[1]:
            raise ValueError("track.band must be [shortest, longest] wavelength with 0 < shortest < longest")


@dataclass(frozen=True)
class ContactSpec:
    """The simulator's creep-force law and the contaminant of its low-adhesion sections."""

    law: Literal["polach", "kalker_she", "fastsim", "polach1999"] = "polach"
    condition: Literal["wet", "leaves", "oil"] = "wet"

    def model(self):  # -> edge.sim.contact.ContactModel (imported late: the sim imports config)
        from edge.sim.contact import contact_model

        return contact_model(self.law, self.condition)


@dataclass(frozen=True)
class RouteSpec:
    start: tuple[float, float] = (52.0, -1.5)  # lat, lon deg
    heading: float = 60.0  # deg true
    polyline: list[tuple[float, float]] | None = None  # [[lat, lon], ...]; replaces start/heading
    altitude: float = 100.0  # m above MSL, for GGA


@dataclass(frozen=True)
class GnssOutage:
    start: float = field(**_nonneg())  # s after the run start
    end: float = field(**_nonneg())


@dataclass(frozen=True)
class GnssSpec:
    rate: float = field(default=10.0, **_pos())  # fixes per s
    latency: float = field(default=0.02, **_nonneg())  # s, fix epoch -> CAN frame
    satellites: int = field(default=10, metadata={"min": 0, "max": 63})
    hdop: float = field(default=0.9, metadata={"min": 0.0, "max": 25.5})
    position_noise: float = field(default=0.0, **_nonneg())  # m, 1 sigma horizontal
    outages: list[GnssOutage] = field(default_factory=list)


@dataclass(frozen=True)
class OutputSpec:
    format: Literal["log", "asc", "blf"] = "log"
    sample_rate: float = field(default=200.0, metadata={"min": 100.0, "max": 1000.0})  # Hz
    drop_fraction: float = field(default=0.0, metadata={"min": 0.0, "max": 0.5})  # of sample frames
    channel: str = "vcan0"  # channel name written into the log
    heartbeat: bool = True  # 1 Hz N_Status frames
    gnss_frames: bool = True  # GNSS_Position / GNSS_Motion frames


@dataclass(frozen=True)
class FaultSpec:
    """A sensor-box fault over [start, end) s of run time (end None = to the end of the run).

    silent: the box sends nothing (samples and heartbeats); stuck: values frozen at the last sample
    before the fault; not_available: the channels carry the DBC's 'not available' code (raw -32768);
    bias: ``value`` (SI) added to the channels; crc: the sample frames carry a wrong CRC.
    """

    node: str
    kind: Literal["silent", "stuck", "not_available", "bias", "crc"]
    start: float = field(default=0.0, **_nonneg())
    end: float | None = field(default=None, **_nonneg())
    channels: list[Literal["ax", "ay", "az", "gx", "gy", "gz"]] = field(
        default_factory=lambda: ["ax", "ay", "az", "gx", "gy", "gz"]
    )
    value: float = 0.0  # for 'bias'


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float = field(**_pos())  # s
    speed: float | None = field(default=None, **_nonneg())  # m/s, constant
    speed_profile: list[tuple[float, float]] | None = None  # [[t, v], ...]
    seed: int = field(default=0, metadata={"min": 0})
    start_time: float = field(default=DEFAULT_START_TIME, **_nonneg())
    dt: float = field(default=0.002, metadata={"min": 1.0e-4, "max": 0.005})
    x0: float = field(default=0.0, **_nonneg())
    adhesion: AdhesionProfile = field(default_factory=AdhesionProfile)
    track: TrackSpec = field(default_factory=TrackSpec)
    contact: ContactSpec = field(default_factory=ContactSpec)
    vehicle_overrides: dict[str, Any] = field(default_factory=dict)
    sensor: SensorParams = field(default_factory=SensorParams)
    route: RouteSpec = field(default_factory=RouteSpec)
    gnss: GnssSpec = field(default_factory=GnssSpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    faults: list[FaultSpec] = field(default_factory=list)
    config: str | None = None  # service config path (resolved against the scenario's folder)
    description: str = ""
    source_file: str | None = None  # set by load_scenario

    # -- derived ---------------------------------------------------------------------------------

    def speed_at(self, t: np.ndarray | float) -> np.ndarray:
        """Forward speed (m/s) at relative time(s) ``t``."""
        t = np.asarray(t, dtype=float)
        if self.speed_profile:
            pts = np.asarray(self.speed_profile, dtype=float)
            return np.interp(t, pts[:, 0], pts[:, 1])
        return np.full(t.shape, float(self.speed or 0.0))

    def distance_covered(self) -> float:
        """Distance (m) the car body covers in ``duration`` (trapezoidal on the speed profile)."""
        t = np.linspace(0.0, self.duration, 2001)
        v = self.speed_at(t)
        return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))

    def config_path(self) -> Path | None:
        if self.config is None:
            return None
        p = Path(self.config)
        if not p.is_absolute() and self.source_file:
            p = Path(self.source_file).parent / p
        return p

    def load_service_config(self) -> EdgeConfig:
        """The service config this scenario names (default: the embedded one)."""
        path = self.config_path()
        if path is not None and not path.is_file():
            raise ConfigError(f"service config not found: {path}", file=self.source_file, key="config")
        return load_config(path)

    def vehicle(self, cfg: EdgeConfig) -> VehicleParams:
        """The config's vehicle with ``vehicle_overrides`` deep-merged on, validated again."""
        if not self.vehicle_overrides:
            return cfg.vehicle
        base = dataclasses.asdict(cfg.vehicle)
        merged = deep_merge(base, self.vehicle_overrides)
        return from_mapping(VehicleParams, merged, key="vehicle_overrides", file=self.source_file)


def check_scenario(scn: Scenario) -> None:
    """Cross-field checks that field metadata cannot express (raise ConfigError with file and key)."""
    file = scn.source_file
    if (scn.speed is None) == (scn.speed_profile is None):
        raise ConfigError(
            "give exactly one of 'speed' (m/s) or 'speed_profile' ([[t, v], ...])", file=file, key="speed"
        )
    if scn.speed_profile is not None:
        if len(scn.speed_profile) < 1:
            raise ConfigError("needs at least one [t, v] point", file=file, key="speed_profile")
        prev = None
        for i, (t, v) in enumerate(scn.speed_profile):
            if v < 0:
                raise ConfigError(f"speed must be >= 0, got {v}", file=file, key=f"speed_profile[{i}]")
            if t < 0 or (prev is not None and t <= prev):
                raise ConfigError("times must be >= 0 and increasing", file=file, key=f"speed_profile[{i}]")
            prev = t
    for i, o in enumerate(scn.gnss.outages):
        if o.end <= o.start:
            raise ConfigError("outage end must be after its start", file=file, key=f"gnss.outages[{i}].end")
    if scn.route.polyline is not None:
        if len(scn.route.polyline) < 2:
            raise ConfigError(
                "a polyline needs at least two [lat, lon] points", file=file, key="route.polyline"
            )
        for i, (lat, lon) in enumerate(scn.route.polyline):
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise ConfigError(
                    "lat must be in [-90, 90], lon in [-180, 180]", file=file, key=f"route.polyline[{i}]"
                )
    lat, lon = scn.route.start
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ConfigError("lat must be in [-90, 90], lon in [-180, 180]", file=file, key="route.start")
    for i, f in enumerate(scn.faults):
        if f.end is not None and f.end <= f.start:
            raise ConfigError("fault end must be after its start", file=file, key=f"faults[{i}].end")
    path = scn.config_path()
    if path is not None and not path.is_file():
        raise ConfigError(f"service config not found: {path}", file=file, key="config")


def check_fault_nodes(scn: Scenario, node_names: list[str]) -> None:
    """Every fault names a node of the service config."""
    for i, f in enumerate(scn.faults):
        if f.node not in node_names:
            raise ConfigError(
                f"unknown node {f.node!r} (config has {', '.join(node_names)})",
                file=scn.source_file,
                key=f"faults[{i}].node",
            )


def scenario_from_mapping(data: Any, *, file: str | None = None, check_vehicle: bool = True) -> Scenario:
    """Build and check a :class:`Scenario` from a mapping (``file`` names it in errors)."""
    if not isinstance(data, dict):
        raise ConfigError("a scenario file must contain a mapping", file=file)
    if "source_file" in data:
        raise ConfigError("unknown key 'source_file'", file=file, key="source_file")
    scn = from_mapping(Scenario, {**data, "source_file": file} if file else data, file=file)
    check_scenario(scn)
    if check_vehicle and (scn.vehicle_overrides or scn.faults):
        cfg = scn.load_service_config()
        scn.vehicle(cfg)  # fail at load, naming the key, not mid-run
        check_fault_nodes(scn, [n.name for n in cfg.nodes])
    return scn


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    """Load a scenario file; a bare name (``leaf-patches``) is looked up in ``config/scenarios/``.

    ``overrides`` (nested mapping, e.g. from ``--set adhesion.base=0.1``) are deep-merged first.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and not p.is_absolute():
        candidate = SCENARIO_DIR / f"{p}.yaml"
        if candidate.exists():
            p = candidate
    data = read_yaml(p)
    if data is None:
        data = {}
    if overrides:
        if not isinstance(data, dict):
            raise ConfigError("a scenario file must contain a mapping", file=str(p))
        data = deep_merge(data, overrides)
    return scenario_from_mapping(data, file=str(p))
