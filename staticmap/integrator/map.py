"""VoxelMapIntegrator: points in hashed voxels with MOS and free-space evidence."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from staticmap.integrator.areas import AreaIndex
from staticmap.integrator.cap import VoxelCap
from staticmap.integrator.carried import carried_points
from staticmap.integrator.casting import (
    CHUNK_SCANS,
    FreeSpaceCaster,
    FreeSpaceHelper,
    HelperBar,
    LocalClaims,
)
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.flags import VoxelFlags
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.near_guard import NearGuard
from staticmap.integrator.pages import PagedArray
from staticmap.integrator.result import MapResult, StreamedMap
from staticmap.integrator.store import ScanStore
from staticmap.integrator.tiles import FreeSpacePlan
from staticmap.scan import DEFAULT_SCAN_PERIOD_S

logger = logging.getLogger(__name__)


__all__ = ["MapResult", "StreamedMap", "VoxelMapIntegrator"]


class VoxelMapIntegrator:
    """Accumulate scans in the world frame; per-scan data (the map's points included) goes to
    ``work_dir``, so memory follows the voxels (the mapped area), not the scans."""

    def __init__(self, config: IntegratorConfig, work_dir: str | Path, mos_threshold: float = 0.0):
        self.config = config
        self.work_dir = Path(work_dir)
        self.work_dir.mkdir(parents=True, exist_ok=True)
        self.mos_threshold = mos_threshold  # log-odds above which a point is moving
        # key -> voxel id by xy area, and per-id state in pages: what the drive has left
        # goes to the work folder (``AreaIndex``, ``PagedArray``)
        self.index = AreaIndex(self.work_dir / "areas", "voxels")
        self.pages = self.work_dir / "pages"
        self.cap = VoxelCap(config, self.pages)  # which points the raw map keeps
        self.voxel_keys = PagedArray(np.int64, self.pages, "voxel_keys")  # per id: its key
        self.store = ScanStore(self.work_dir)
        self.stored_points = 0  # the raw map's points (under the cap), over all scans
        self.scans: list[int] = []
        # Scans added before their labels (a labeler in another process) whose log-odds have
        # not come yet (``set_log_odds``).
        self._late: set[int] = set()
        self._late_points: dict[int, int] = {}  # their points under the cap
        self.guard = PersistenceGuard(config.guard, self.work_dir)
        self.near_guard = (
            NearGuard(config.near_guard, self.work_dir / "near_guard")
            if config.mos_min_range > 0
            else None
        )
        # Per voxel id, in pages: void, held-out void, guarded, MOS-flagged (``flags.py``);
        # the properties below give them whole.
        self.flags = VoxelFlags(self.pages)
        self.held_out_count = 0
        self._ground_scans: int | None = None  # ``_mos_scans``, once decided

    @property
    def void(self) -> np.ndarray | None:
        """Per voxel id: seen free by the removal's scans (the whole array: small maps)."""
        return self.flags.whole("void")

    @property
    def held_out_void(self) -> np.ndarray | None:
        return self.flags.whole("held_out_void")

    @property
    def guarded(self) -> np.ndarray:
        """Per voxel id: persistent, decided for every voxel (the build decides it only for
        the voxels MOS flags: ``decide_guard``)."""
        if "guarded" not in self.flags or not self.flags.guard_everywhere:
            self.decide_guard(everywhere=True)
        return self.flags.whole("guarded")

    def add_scan(
        self,
        index: int,
        world_points: np.ndarray,
        origin: np.ndarray,
        log_odds: np.ndarray | None,
        intensity: np.ndarray | None = None,
        moving_gt: np.ndarray | None = None,
        timestamp: float | None = None,
        ground: np.ndarray | None = None,
        near_ground: np.ndarray | None = None,
    ) -> None:
        """Insert one scan; ``timestamp`` (seconds) defaults to ``index`` scans at 10 Hz;
        ``ground``: which points are ground (the segmenter's; None: none), ``near_ground``:
        which are just above it (ground for MOS only).

        ``log_odds`` None: the labels come later (``set_log_odds``, before ``result``); the
        geometry (voxels, guard hits, free space) does not need them."""
        n = len(world_points)
        timestamp = index * DEFAULT_SCAN_PERIOD_S if timestamp is None else timestamp
        keys = voxel_keys(world_points, self.config.voxel_size)
        before = len(self.index)
        unique, distinct, inverse = self.index.insert_numbered(keys)
        ids = distinct[inverse]
        new = distinct >= before  # ids are given in order: the voxels this scan created
        self.voxel_keys.resize(len(self.index))
        self.voxel_keys.scatter(distinct[new], unique[new])
        self.guard.add_scan(world_points, origin, timestamp)
        if self.near_guard is not None:
            on_ground = _ground_or_near(ground, near_ground)
            if on_ground is None:
                on_ground = np.zeros(n, bool)
            self.near_guard.add_scan(world_points, origin, timestamp, on_ground)
        self.flags.drop("guarded")
        kept = self.cap.keep(ids, world_points, len(self.index), (distinct, inverse))
        if log_odds is not None:
            self._mark_mos(ids, log_odds)  # at the plain threshold: every voxel asked
        if ground is not None:
            self.flags.mark_ground(ids, ground, len(self.index))
        for paged in (self.index, self.cap, self.voxel_keys, self.flags):
            paged.advance()
        intensity = np.zeros(n, np.float32) if intensity is None else intensity
        moving_gt = np.zeros(n, bool) if moving_gt is None else moving_gt
        carried = None
        if log_odds is not None and ground is not None:
            carried = self._carried(world_points, ground, near_ground, log_odds)
        self.store.write(
            index,
            np.asarray(world_points, np.float32),
            ids,
            origin,
            moving_gt,
            kept,
            intensity,
            ground,
            near_ground,
            carried,
        )
        self.stored_points += int(kept.sum())
        if log_odds is None:
            self._late.add(index)
            self._late_points[index] = int(kept.sum())
        else:
            self.store.write_log_odds(index, log_odds)
        self.scans.append(index)

    def set_log_odds(self, index: int, log_odds: np.ndarray) -> None:
        """The moving log-odds of a scan added without them (``add_scan(log_odds=None)``)."""
        if index not in self._late:
            raise ValueError(f"scan {index} was not added without log-odds")
        self.store.write_log_odds(index, log_odds)
        self._late.discard(index)
        self._late_points.pop(index, None)
        data = self.store.read(index)
        self._mark_mos(data["voxel"], log_odds)
        self.flags.drop("guarded")  # decided again, with this scan's flags
        if data["mos_ground"].any():
            carried = self._carried(data["points"], data["mos_ground"], None, log_odds)
            if carried.any():
                self.store.write_carried(index, carried)

    def _carried(self, points, ground, near_ground, log_odds) -> np.ndarray:
        """Which ground points a flagged mover stands on (``integrator.carried``)."""
        mos_ground = _ground_or_near(ground, near_ground)
        flagged = np.asarray(log_odds) > self.mos_threshold
        return carried_points(points, mos_ground, flagged, self.config.ground.carried_column)

    def _mark_mos(
        self, voxel: np.ndarray, log_odds: np.ndarray, ground: np.ndarray | None = None
    ) -> None:
        """Which voxels hold a point the labeler flags (the ones the guard is asked about)."""
        if self.config.use_mos:
            self.flags.mark_mos(voxel, self._flagged(log_odds, ground), len(self.index))

    def _flagged(
        self, log_odds: np.ndarray, ground: np.ndarray | None, near: np.ndarray | None = None
    ) -> np.ndarray:
        """MOS flags: log-odds above the threshold, by ``ground.mos_margin`` more on ground
        points; none on the points ``near`` (``near_persistent``)."""
        threshold = self.mos_threshold
        if ground is not None and self.config.ground.mos_margin:
            threshold = threshold + self.config.ground.mos_margin * np.asarray(ground, bool)
        flagged = np.asarray(log_odds) > threshold
        return flagged if near is None else flagged & ~np.asarray(near, bool)

    def near_persistent(self, points: np.ndarray, origin: np.ndarray) -> np.ndarray | None:
        """Which points of a scan lie within ``mos_min_range`` of its sensor, in a place the
        near guard finds persistent: MOS alone does not remove them (None: the rule is off).
        Asked once every scan is in."""
        radius = self.config.mos_min_range
        if self.near_guard is None:
            return None
        offset = np.asarray(points, np.float64) - np.asarray(origin, np.float64).reshape(1, 3)
        near = np.einsum("ij,ij->i", offset, offset) < radius * radius
        near[near] = self.near_guard.persistent(np.asarray(points)[near])
        return near

    def _check_labelled(self) -> None:
        """Every late scan has its log-odds."""
        if self._late:
            raise RuntimeError(
                f"{len(self._late)} scans still wait for their log-odds (set_log_odds)"
            )

    def scan_data(self) -> Iterator[tuple[int, dict]]:
        """Per-scan data saved by ``add_scan``, one scan at a time: points, voxel, origin,
        log_odds, moving_gt, kept (indices of the raw map's points) and their intensity."""
        for index in self.scans:
            yield index, self.store.read(index)

    def held_out(self, position: int) -> bool:
        """Whether the scan at this position of the sequence is held out of the removal."""
        every = self.config.holdout_every
        return every > 0 and position % every == every - 1

    def integrate_free_space(self, progress=None, helper: FreeSpaceHelper | None = None) -> None:
        """Cast every scan's rays: the per-voxel 'seen free' flags (``flags``, ``void``).

        Held-out scans' rays go to a tally of their own (``held_out_void``), never to ``void``.
        ``helper`` (another process, the build's worker) casts a share of the scans; the
        result is the same.
        """
        held_out = [self.held_out(position) for position in range(len(self.scans))]
        self.held_out_count = int(sum(held_out))
        files = [self.store.scan_file(index) for index in self.scans]
        origins = np.array([self.store.origins[index] for index in self.scans]).reshape(-1, 3)
        plan = FreeSpacePlan(
            self.config, self.index, self.guard, origins, self.work_dir, CHUNK_SCANS
        )
        if plan.count > 1:
            logger.info(
                "free space: %d groups of tiles, %d scan casts for %d scans",
                plan.count,
                sum(len(s) for s in plan.scans),
                len(self.scans),
            )
        claims = LocalClaims()
        self.flags.ground.resize(len(self.index))  # every voxel, ground or not
        near_guard = self.near_guard.guard if self.near_guard is not None else None
        for paged in (self.index, self.voxel_keys, self.guard, self.flags.ground, near_guard):
            if paged is not None:
                paged.flush()  # on disk: a group reads its areas, the helper everything
        parts = (
            self.config,
            self.index,
            self.guard,
            origins,
            plan,
            self.voxel_keys,
            self.flags.ground,
            near_guard,
        )  # the caster's, in this process and in the helper's
        if helper is not None:  # the task first: the helper builds its caster meanwhile
            setup = FreeSpaceCaster.save_setup(self.work_dir / "free_space_setup.pkl", *parts)
            claims = helper.cast(setup, files, held_out, len(plan.chunks))
        caster = FreeSpaceCaster(*parts)
        if helper is not None and progress is not None:
            progress = HelperBar(progress, helper)  # the bar counts the helper's scans too
        caster.cast(files, held_out, claims, progress)
        if helper is not None:
            if progress is not None:  # the rest is the helper's (the worker ends its labels first)
                progress.set_postfix_str("the rest: the worker process", refresh=True)
            tallies = helper.cast_result(None if progress is None else progress.poll)
            if progress is not None:
                progress.done()
            if tallies is not None:
                caster.add(tallies)
        self.flags.drop("held_out_void")
        held_out_void = (
            self.flags.new("held_out_void", len(self.index)) if self.held_out_count else None
        )
        void = self.flags.new("void", len(self.index))
        caster.finish(void, held_out_void)
        self.flags.drop("guarded")  # decided when every scan's log-odds are in (``streamed``)
        logger.info("free space: %d of %d voxels seen through", void.sum(), len(self.index))

    def decide_guard(self, everywhere: bool = False) -> PagedArray:
        """Per voxel id: protected from MOS evidence by the persistence guard, only for the
        voxels holding a point MOS flags unless ``everywhere`` (``VoxelFlags.decide_guard``).
        Without a free-space pass nothing says which scans saw a cell empty: nothing is."""
        return self.flags.decide_guard(self.index, self.guard, self.config, everywhere)

    def _guarded(self, voxel: np.ndarray) -> np.ndarray:
        if "guarded" not in self.flags:
            self.decide_guard()  # no free-space pass: the guard protects nothing
        return self.flags.of("guarded", voxel)

    def _void(self, voxel: np.ndarray) -> np.ndarray:
        """The void flag of these voxels where the removal uses free space, else False."""
        return (
            self.flags.of("void", voxel)
            if self.config.use_free_space
            else np.zeros(len(voxel), bool)
        )

    def _mos(
        self,
        log_odds: np.ndarray,
        voxel: np.ndarray,
        ground: np.ndarray | None = None,
        carried: np.ndarray | None = None,
        near: np.ndarray | None = None,
    ) -> np.ndarray:
        """MOS evidence after the guard: moving by the labeler and not persistently hit."""
        if not self.config.use_mos:
            return np.zeros(len(voxel), bool)
        on_ground = self._on_ground(ground, voxel, carried)
        return self._flagged(log_odds, on_ground, near) & ~self._guarded(voxel)

    def _on_ground(
        self, ground: np.ndarray | None, voxel: np.ndarray, carried: np.ndarray | None = None
    ) -> np.ndarray | None:
        """Ground points for MOS: in a voxel where ``ground.mos_scans`` or more scans had a
        ground point. The road is found again scan after scan; the feet of a walker or the
        wheels of a car the segmenter took for ground are there for one scan. Where one scan
        is enough (low-rate drives), ``ground``, the points' own flags (ground or just above
        it), count too. ``carried`` points (under a flagged mover) are not."""
        if len(self.flags.ground) == 0:
            return ground
        scans = self._mos_scans()
        on = self.flags.ground_scans(voxel) >= scans
        if scans == 1 and ground is not None:  # and the points just above the ground
            on |= np.asarray(ground, bool)
        if carried is not None:
            on &= ~np.asarray(carried, bool)
        return on

    def _mos_scans(self) -> int:
        """``ground.mos_scans``, or from the map: 2 where the median ground voxel was found
        by 2 scans or more, else 1 (decided once, when every scan is in)."""
        if self.config.ground.mos_scans is not None:
            return self.config.ground.mos_scans
        if self._ground_scans is None:
            counts = self.flags.ground.to_array()
            counts = counts[counts > 0]
            self._ground_scans = 2 if len(counts) and np.median(counts) >= 2 else 1
            logger.info(
                "MOS ground margin: voxels with ground from %d scan(s) or more", self._ground_scans
            )
        return self._ground_scans

    def moving_points(
        self,
        log_odds: np.ndarray,
        voxel: np.ndarray,
        ground: np.ndarray | None = None,
        carried: np.ndarray | None = None,
        near: np.ndarray | None = None,
    ) -> np.ndarray:
        """The decision for points with these log-odds in these voxels (``ground``: which are
        ground points, ``carried``: which of them a flagged mover stands on, ``near``: which
        lie near their sensor in a persistent place, ``near_persistent``)."""
        return self._mos(log_odds, voxel, ground, carried, near) | self._void(voxel)

    def result(self) -> MapResult:
        """The whole map in memory (small maps, tests); the build streams ``streamed()``."""
        return self.streamed().materialize()

    def streamed(self, without_late: bool = False) -> StreamedMap:
        """The map's decision, read back from the store one scan at a time on each pass;
        ``without_late``: the scans still waiting for their log-odds are left out (the online
        mapper's map between windows), else there must be none."""
        if not without_late:
            self._check_labelled()
        if "guarded" not in self.flags:
            self.decide_guard()  # decided once, before any chunk
        skip = frozenset(self._late) if without_late else frozenset()
        raw = self.stored_points - sum(self._late_points[index] for index in skip)

        def chunks() -> Iterator[MapResult]:
            for _index, chunk, _moving in self._decided(every_point=False, skip=skip):
                yield chunk

        return StreamedMap(chunks, len(self.index), self.held_out_count, raw_points=raw)

    def labelled_chunks(self) -> Iterator[tuple[int, MapResult, np.ndarray]]:
        """Per scan: (index, the ``streamed()`` chunk, the moving flag of every point of the
        scan): the map and the .label files from one read of the store and one decision."""
        self._check_labelled()
        if "guarded" not in self.flags:
            self.decide_guard()
        yield from self._decided(every_point=True)

    def _decided(
        self, every_point: bool, skip: frozenset = frozenset()
    ) -> Iterator[tuple[int, MapResult, np.ndarray | None]]:
        """Per scan: its map chunk and, with ``every_point``, every point's moving flag. Each
        flag is gathered once per scan (for the kept points, or for every point and then
        indexed: the same values, elementwise)."""
        held_out = "held_out_void" in self.flags
        for index in self.scans:
            if index in skip:
                continue
            if every_point:
                data = self.store.read(index)
                kept = data["kept"]
            else:  # the kept rows alone
                data = self.store.read_kept(index)
                kept = slice(None)
            voxel, log_odds = data["voxel"], data["log_odds"]
            void, guarded = self._void(voxel), self._guarded(voxel)
            on_ground = self._on_ground(data["mos_ground"], voxel, data["carried"])
            near = self.near_persistent(data["points"], data["origin"])
            mos = (
                self._flagged(log_odds, on_ground, near)
                if self.config.use_mos
                else np.zeros(len(voxel), bool)
            )
            moving = (mos & ~guarded) | void  # ``moving_points``
            held_out_void = self.flags.of("held_out_void", voxel) if held_out else None
            every = moving if every_point else None
            if every_point:
                moving, void, guarded, mos, voxel = (
                    a[kept] for a in (moving, void, guarded, mos, voxel)
                )
                held_out_void = None if held_out_void is None else held_out_void[kept]
            yield (
                index,
                MapResult(
                    points=data["points"][kept],
                    intensity=data["intensity"],
                    moving=moving,
                    moving_gt=data["moving_gt"][kept],
                    void=void,
                    voxels=len(self.index),
                    mos=mos,
                    guarded=guarded,
                    held_out_void=held_out_void,
                    held_out_scans=self.held_out_count,
                    voxel=voxel,
                ),
                every,
            )

    def scan_labels(self) -> Iterator[tuple[int, np.ndarray]]:
        """(scan index, moving flag of every point of the scan), for the per-scan .label files."""
        self._check_labelled()
        for index, data in self.scan_data():
            yield index, self.scan_moving(data)

    def scan_moving(self, data: dict[str, np.ndarray], rows=slice(None)) -> np.ndarray:
        """``moving_points`` of these ``rows`` of a stored scan (``ScanStore.read``'s dict)."""
        return self.moving_points(
            data["log_odds"][rows],
            data["voxel"][rows],
            data["mos_ground"][rows],
            data["carried"][rows],
            self.near_persistent(data["points"][rows], data["origin"]),
        )


def _ground_or_near(ground: np.ndarray | None, near_ground: np.ndarray | None) -> np.ndarray | None:
    """The points that are ground or just above it (the store's ``mos_ground``); None: no
    ground known."""
    if ground is None:
        return None
    on = np.asarray(ground, bool)
    return on if near_ground is None else on | np.asarray(near_ground, bool)
