"""Track sites: estimates and events of every vehicle combined into places on the network.

Pure logic, no I/O. The spatial index is a fixed metric grid (square cells of ``cell_m`` metres
side, rows along latitude, columns sized by the cosine of each row's centre latitude), chosen over
bins snapped along a route because the control centre holds no track geometry: a grid needs only
GPS, gives every vehicle on the same stretch the same site id, and is stable across restarts.

Evidence rules (constants in ``WaysideConfig``):

* A *pass* is one vehicle's run of observations in one site; a gap longer than ``pass_gap`` s
  starts a new pass. A pass's class is the worst class it saw (any wheelset); it is final once the
  vehicle has been silent in the site for ``pass_gap`` s (at the time ``tick`` is given).
* Each vehicle's latest low / very-low observation at a site is one *report*. Reports of distinct
  vehicles are independent confirmations; more reports by one vehicle replace its own.
* Confidence is the noisy-OR of the reports, each decaying with a half-life:
  ``c(t) = 1 - prod_v (1 - p * 2 ** (-(t - t_v) / half_life))`` with ``p = report_confidence``.
* Status: red while a current report is very low, amber while any is low, green otherwise. A site
  returns to green only after ``dry_passes_to_clear`` finished dry passes after its last report:
  silence lowers the confidence but never clears a site.
* Risk (the table's order): severity (red 1, amber 0.5, green 0) times confidence.

``Site.state()`` is everything these rules need to carry on (reports, passes open and recent,
counts); ``SiteIndex.restore`` rebuilds sites from it, so a restarted control centre continues
from its store exactly where it stopped.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

M_PER_DEG = 111_320.0  # metres per degree of latitude (and of longitude at the equator)

CLASS_RANK = {"dry": 0, "low": 1, "very_low": 2}
RANK_CLASS = {v: k for k, v in CLASS_RANK.items()}
SEVERITY = {"red": 1.0, "amber": 0.5, "green": 0.0}
GOOD_FIXES = ("3d", "2d")  # positions that place an observation (stale, no_fix and none do not)


@dataclass(frozen=True)
class SiteRules:
    """The constants of the evidence rules (see the module docstring)."""

    cell_m: float = 200.0
    pass_gap: float = 120.0
    report_confidence: float = 0.5
    half_life: float = 3600.0
    dry_passes_to_clear: int = 2
    recent_passes: int = 8

    @classmethod
    def from_config(cls, cfg) -> SiteRules:
        return cls(cell_m=cfg.cell_m, pass_gap=cfg.pass_gap, report_confidence=cfg.report_confidence,
                   half_life=cfg.half_life, dry_passes_to_clear=cfg.dry_passes_to_clear,
                   recent_passes=cfg.recent_passes)


def cell_of(lat: float, lon: float, cell_m: float) -> tuple[int, int]:
    """Grid cell (row, col) of a position: rows of ``cell_m`` along the meridian, columns of
    ``cell_m`` along the row's centre parallel."""
    row = math.floor(lat * M_PER_DEG / cell_m)
    col = math.floor(lon * _m_per_deg_lon(row, cell_m) / cell_m)
    return row, col


def cell_centre(row: int, col: int, cell_m: float) -> tuple[float, float]:
    lat = (row + 0.5) * cell_m / M_PER_DEG
    return lat, (col + 0.5) * cell_m / _m_per_deg_lon(row, cell_m)


def _m_per_deg_lon(row: int, cell_m: float) -> float:
    lat_c = (row + 0.5) * cell_m / M_PER_DEG
    return M_PER_DEG * max(0.01, math.cos(math.radians(lat_c)))


def site_id(row: int, col: int, cell_m: float) -> str:
    return f"g{int(cell_m)}:{row}:{col}"


def decayed(p: float, age: float, half_life: float) -> float:
    """One report's weight ``p * 2**(-age/half_life)``; a report from the future counts as new."""
    return p * 2.0 ** (-max(0.0, age) / half_life)


def noisy_or(weights) -> float:
    prod = 1.0
    for w in weights:
        prod *= 1.0 - w
    return 1.0 - prod


@dataclass(slots=True)
class Pass:
    vehicle: str
    start: float
    end: float
    worst: int  # CLASS_RANK
    min_mu: float | None = None
    closed: bool = False



@dataclass(slots=True)
class Report:
    t: float
    rank: int
    mu: float | None


@dataclass(slots=True)
class Site:
    site_id: str
    row: int
    col: int
    lat: float
    lon: float
    first_seen: float
    last_seen: float
    latest_class: str = "dry"
    latest_mu: float | None = None
    worst_rank: int = 0
    passes: int = 0
    dry_since_report: int = 0
    cleared_at: float | None = None
    vehicles: set[str] = field(default_factory=set)
    reports: dict[str, Report] = field(default_factory=dict)
    recent: deque = field(default_factory=deque)
    open: dict[str, Pass] = field(default_factory=dict)  # vehicle -> its pass in progress here

    @property
    def status(self) -> str:
        if not self.reports:
            return "green"
        return "red" if max(r.rank for r in self.reports.values()) >= 2 else "amber"

    def confidence(self, now: float, rules: SiteRules) -> float:
        return noisy_or(decayed(rules.report_confidence, now - r.t, rules.half_life)
                        for r in self.reports.values())

    def risk(self, now: float, rules: SiteRules) -> float:
        return SEVERITY[self.status] * self.confidence(now, rules)

    def summary(self, now: float, rules: SiteRules) -> dict:
        # one loop for status, confidence and the lowest μ: every observed site is summarised each
        # store_sites_interval (same arithmetic, in the same order, as confidence() and status)
        reports = self.reports
        if reports:
            p, h = rules.report_confidence, rules.half_life
            prod, top, mu_min = 1.0, 0, None
            for r in reports.values():
                prod *= 1.0 - decayed(p, now - r.t, h)
                if r.rank > top:
                    top = r.rank
                if r.mu is not None and (mu_min is None or r.mu < mu_min):
                    mu_min = r.mu
            conf = 1.0 - prod
            status = "red" if top >= 2 else "amber"
        else:
            conf, status, mu_min = 0.0, "green", None
        return {
            "site_id": self.site_id, "lat": round(self.lat, 6), "lon": round(self.lon, 6),
            "status": status, "latest_class": self.latest_class, "worst_class": RANK_CLASS[self.worst_rank],
            "latest_mu": self.latest_mu, "report_min_mu": mu_min,
            "confidence": round(conf, 4), "risk": round(SEVERITY[status] * conf, 4),
            "vehicles": len(self.vehicles), "passes": self.passes,
            "confirmations": len(reports), "dry_passes_since_report": self.dry_since_report,
            "first_seen": self.first_seen, "last_seen": self.last_seen, "cleared_at": self.cleared_at,
        }

    def state(self) -> dict:
        """Everything the evidence rules need to carry on after a restart (``SiteIndex.restore``):
        the summary can be recomputed from it at any later time (confidence decays by age)."""
        return {"v": 1, "first_seen": self.first_seen, "last_seen": self.last_seen,
                "latest_class": self.latest_class, "latest_mu": self.latest_mu, "worst_rank": self.worst_rank,
                "passes": self.passes, "dry_since_report": self.dry_since_report,
                "cleared_at": self.cleared_at, "vehicles": sorted(self.vehicles),
                "reports": {v: [r.t, r.rank, r.mu] for v, r in self.reports.items()},
                "recent": [[p.vehicle, p.start, p.end, p.worst, p.min_mu] for p in self.recent],
                "open": [[p.vehicle, p.start, p.end, p.worst, p.min_mu] for p in self.open.values()]}


class SiteIndex:
    """All sites of the network, fed observation by observation (in any vehicle interleaving)."""

    def __init__(self, rules: SiteRules | None = None) -> None:
        self.rules = rules or SiteRules()
        self.sites: dict[str, Site] = {}
        self._with_open: set[str] = set()  # ids of the sites with a pass in progress
        self.changed: set[str] = set()  # site ids changed since the last take_changed()
        self.hot: set[str] = set()  # ids of the sites with reports (amber or red)
        # vehicle -> [lat, lon, site, pass] of its latest observation: the other wheelsets of the same
        # fix, and the next fixes inside the same cell, skip the grid arithmetic and the lookups
        self._last: dict[str, list] = {}
        self.data_time = 0.0  # the latest observation time seen (the 'data clock')
        self.counters = {"observations": 0, "passes": 0, "passes_closed": 0, "clears": 0,
                         "ignored_unknown": 0, "ignored_no_position": 0}

    # ------------------------------------------------------------------ feeding
    def observe(self, vehicle: str, t: float, lat: float | None, lon: float | None,
                adhesion_class: str, mu: float | None = None) -> Site | None:
        """One observation of one vehicle; ``adhesion_class`` dry, low or very_low (others ignored)."""
        if lat is None or lon is None or not (math.isfinite(lat) and math.isfinite(lon)):
            self.counters["ignored_no_position"] += 1
            return None
        rank = CLASS_RANK.get(adhesion_class)
        if rank is None:
            self.counters["ignored_unknown"] += 1
            return None
        self.counters["observations"] += 1
        r = self.rules
        last = self._last.get(vehicle)
        if last is not None and last[0] == lat and last[1] == lon:
            site = last[2]  # the other wheelsets of the same fix: same cell
        else:
            row, col = cell_of(lat, lon, r.cell_m)
            sid = site_id(row, col, r.cell_m)
            if last is not None and last[2].site_id == sid:
                site = last[2]
            else:
                site = self.sites.get(sid)
                if site is None:
                    clat, clon = cell_centre(row, col, r.cell_m)
                    site = self.sites[sid] = Site(sid, row, col, clat, clon, first_seen=t, last_seen=t)
                last = None
            if last is None:
                last = self._last[vehicle] = [lat, lon, site, None]
            else:
                last[0], last[1] = lat, lon
        sid = site.site_id
        if t > self.data_time:
            self.data_time = t
        p = last[3]
        if p is None or p.closed:
            p = last[3] = site.open.get(vehicle)
        if p is not None and t - p.end > r.pass_gap:
            self._close(site, site.open.pop(vehicle))
            p = None
        if p is None:
            p = last[3] = site.open[vehicle] = Pass(vehicle, t, t, rank, mu)
            self._with_open.add(sid)
            site.passes += 1
            site.vehicles.add(vehicle)
            self.counters["passes"] += 1
        else:
            if t > p.end:
                p.end = t
            if rank > p.worst:
                p.worst = rank
            if mu is not None and (p.min_mu is None or mu < p.min_mu):
                p.min_mu = mu
        if rank >= 1:
            prev = site.reports.get(vehicle)
            if prev is None or t >= prev.t:
                # within one pass the vehicle's report keeps the worst class it saw
                same_pass = prev is not None and t - prev.t <= r.pass_gap
                site.reports[vehicle] = Report(t, max(rank, prev.rank) if same_pass else rank, mu)
            site.dry_since_report = 0
            self.hot.add(sid)
        if rank > site.worst_rank:
            site.worst_rank = rank
        if t >= site.last_seen:
            site.last_seen = t
            site.latest_class = adhesion_class
            site.latest_mu = mu
        elif t < site.first_seen:
            site.first_seen = t
        self.changed.add(sid)
        return site

    def observe_event(self, doc: dict) -> list[str]:
        """A low-adhesion event: a report in every site its start..end (or last) segment touches."""
        cls = doc.get("adhesion_class")
        sp = _good(doc.get("start_position"))
        ep = _good(doc.get("end_position")) or _good(doc.get("last_position"))
        if sp.get("lat") is None or sp.get("lon") is None:
            self.counters["ignored_no_position"] += 1
            return []
        t0 = doc.get("start_time") or 0.0
        t1 = doc.get("end_time") or doc.get("last_time") or t0
        pts = [(sp["lat"], sp["lon"], t0)]
        if ep.get("lat") is not None and ep.get("lon") is not None:
            dist = _metres(sp["lat"], sp["lon"], ep["lat"], ep["lon"])
            n = max(1, min(1000, math.ceil(dist / (self.rules.cell_m / 2))))
            pts = [(sp["lat"] + (ep["lat"] - sp["lat"]) * k / n, sp["lon"] + (ep["lon"] - sp["lon"]) * k / n,
                    t0 + (t1 - t0) * k / n) for k in range(n + 1)]
        seen: list[str] = []
        for lat, lon, t in pts:
            s = self.observe(str(doc.get("vehicle")), t, lat, lon, cls, doc.get("worst_mu"))
            if s is not None and s.site_id not in seen:
                seen.append(s.site_id)
        return seen

    def tick(self, now: float | None = None) -> int:
        """Close the passes silent for longer than ``pass_gap`` at ``now`` (default: data time)."""
        now = self.data_time if now is None else now
        gap = self.rules.pass_gap
        n = 0
        for sid in list(self._with_open):
            site = self.sites[sid]
            for veh in [v for v, p in site.open.items() if now - p.end > gap]:
                self._close(site, site.open.pop(veh))
                n += 1
            if not site.open:
                self._with_open.discard(sid)
        return n

    def _close(self, site: Site, p: Pass) -> None:
        p.closed = True
        self.counters["passes_closed"] += 1
        site.recent.append(p)
        while len(site.recent) > self.rules.recent_passes:
            site.recent.popleft()
        latest_report = max((r.t for r in site.reports.values()), default=None)
        if p.worst == 0 and latest_report is not None and p.start > latest_report:
            site.dry_since_report += 1
            if site.dry_since_report >= self.rules.dry_passes_to_clear:
                site.reports.clear()
                self.hot.discard(site.site_id)
                site.cleared_at = p.end
                self.counters["clears"] += 1
        self.changed.add(site.site_id)

    def restore(self, states: dict[str, dict]) -> int:
        """Rebuild sites from their ``Site.state()`` (site id -> state), e.g. from the fleet store
        after a restart; returns how many. Rows of another grid (``cell_m``) are skipped."""
        n = 0
        prefix = f"g{int(self.rules.cell_m)}:"
        for sid, st in states.items():
            if not sid.startswith(prefix) or not st or st.get("v") != 1:
                continue
            _g, row, col = sid.split(":")
            row, col = int(row), int(col)
            clat, clon = cell_centre(row, col, self.rules.cell_m)
            site = Site(sid, row, col, clat, clon, first_seen=st["first_seen"], last_seen=st["last_seen"],
                        latest_class=st["latest_class"], latest_mu=st["latest_mu"],
                        worst_rank=st["worst_rank"], passes=st["passes"],
                        dry_since_report=st["dry_since_report"], cleared_at=st["cleared_at"],
                        vehicles=set(st["vehicles"]),
                        reports={v: Report(*r) for v, r in st["reports"].items()},
                        recent=deque(Pass(*p) for p in st["recent"]),
                        open={p[0]: Pass(*p) for p in st["open"]})
            self.sites[sid] = site
            if site.reports:
                self.hot.add(sid)
            if site.open:
                self._with_open.add(sid)
            if site.last_seen > self.data_time:
                self.data_time = site.last_seen
            n += 1
        return n

    # ------------------------------------------------------------------ reading
    def take_changed(self) -> set[str]:
        out, self.changed = self.changed, set()
        return out

    def ranked(self, now: float, *, since: float | None = None, include_green: bool = True) -> list[dict]:
        """Site summaries by risk (then newest first), optionally only those seen since ``since``."""
        out = [s.summary(now, self.rules) for s in self.sites.values()
               if (since is None or s.last_seen >= since) and (include_green or s.reports)]
        out.sort(key=lambda d: (-d["risk"], -d["last_seen"], d["site_id"]))
        return out


def _good(pos: dict | None) -> dict:
    """A position only if it is a current fix: a stale one is the last good fix, maybe far behind."""
    return pos if pos and pos.get("fix", "3d") in GOOD_FIXES else {}


def _metres(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    dy = (lat2 - lat1) * M_PER_DEG
    dx = (lon2 - lon1) * M_PER_DEG * math.cos(math.radians((lat1 + lat2) / 2))
    return math.hypot(dx, dy)
