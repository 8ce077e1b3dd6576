"""Evidence for docs/performance-decode.md: profiles, the two ways' cross-over, the fault/flood comparison.

    python edge/bench/_decode_ways.py profile LOG SIZE decode|align    # cProfile of SIZE-frame calls
    python edge/bench/_decode_ways.py ways LOG SIZES                    # ms per call, per-id vs stacked
    python edge/bench/_decode_ways.py faults OUT.json [--tree DIR]      # everything a faulted run gives
    python edge/bench/_decode_ways.py diff A.json B.json                # compare two ``faults`` outputs

``faults`` feeds a 20 s simulated run with the realistic faults of :mod:`edge.bench.fuzz` every 0.6 s,
and the same run flooded with 40 000 mutated frames, to ``Pipeline.feed_batch`` whole, in 65 536-frame
chunks and in random 8-600-frame splits (arrays; lists with every call vectorised; lists with the
default threshold), and writes the repr of every estimate and ``Pipeline.stats()``. Run it once per
tree (``--tree`` imports ``edge`` from another checkout; run as a script for that) and ``diff``.
"""

from __future__ import annotations

import sys
from pathlib import Path


def _tree_first() -> None:
    argv = sys.argv[1:]
    tree = next((argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--tree"), None)
    if tree:
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__name__.lower()
                            and "editable" not in getattr(f, "__name__", "").lower()]
        sys.path.insert(0, str(Path(tree).resolve()))


def profile(log: str, size: int, what: str) -> None:
    import cProfile
    import pstats

    from edge.align import ChunkAligner
    from edge.config import load_config
    from edge.decode.batch import BatchDecoder, LogChunks, arrays_from_messages

    cfg = load_config()
    fa = next(iter(LogChunks(log, 48_000)))
    msgs = [fa.message(i) for i in range(len(fa))]
    parts = [arrays_from_messages(msgs[i : i + size]) for i in range(0, len(msgs), size)]
    dec, al = BatchDecoder(cfg), ChunkAligner(cfg)
    pr = cProfile.Profile()
    if what == "decode":
        pr.enable()
        for p in parts:
            dec.decode(p)
        pr.disable()
    else:
        items = [dec.decode(p) for p in parts]
        pr.enable()
        for it in items:
            al.push(it.ts, it.node_idx, it.values, it.speed)
        pr.disable()
    pstats.Stats(pr).sort_stats("tottime").print_stats(20)


def ways(log: str, sizes: list[int]) -> None:
    from edge import align
    from edge.bench.replay import call_costs
    from edge.decode import batch, plausibility

    for label, thr in (("per id / node / series", -1), ("stacked", 10**9)):
        batch.STACKED_MAX_FRAMES = plausibility.STACKED_MAX_ITEMS = thr
        align.SERIES_WAY_ITEMS = align.SERIES_WAY_TICKS = thr
        res = call_costs(log, sizes, frames=24_000)
        print(label, {k: {"decode_ms": v["decode_ms_per_call"], "align_ms": v["align_ms_per_call"]}
                      for k, v in res.items()}, flush=True)


def faults(out: str) -> None:
    import json

    import numpy as np

    import edge
    from edge.bench import fuzz
    from edge.decode.batch import arrays_from_messages
    from edge.pipeline import Pipeline

    cfg, frames = fuzz.clean_log(20.0)
    rng = np.random.default_rng(5)
    f = fuzz.Faults(cfg, frames)
    nodes = [n.name for n in cfg.nodes]
    at, k = 0.7, 0
    while at < 19.0:
        fuzz.inject(f, fuzz.CYCLE[k % len(fuzz.CYCLE)], nodes[int(rng.integers(0, len(nodes)))], at, rng)
        at += 0.6
        k += 1
    logs = {"faults": arrays_from_messages(f.frames), "flood": fuzz.flood(cfg, frames, 40_000, seed=3)}

    def run(fa, splits, vmin, as_list):
        p = Pipeline(cfg)
        p.vector_min_frames = vmin
        got = []
        msgs = [fa.message(i) for i in range(len(fa))] if as_list else None
        for a, b in zip(splits[:-1], splits[1:], strict=True):
            got += p.feed_batch(msgs[a:b] if as_list else fa.slice(a, b))
        got += p.finish()
        return {"estimates": [repr(e) for e in got], "stats": json.loads(json.dumps(p.stats(), default=repr))}

    res: dict = {"edge": edge.__file__}
    for name, fa in logs.items():
        n = len(fa)
        cuts = np.cumsum(np.random.default_rng(11).integers(8, 600, n // 8))
        rnd = [0, *(int(c) for c in cuts if c < n), n]
        for label, splits, vmin, as_list in (
            ("whole", [0, n], 0, False),
            ("65536", [*range(0, n, 65536), n], 0, False),
            ("random-8-600-arrays", rnd, 0, False),
            ("random-8-600-lists-vectorised", rnd, 0, True),
            ("random-8-600-lists-default", rnd, 300, True),
        ):
            res[f"{name}/{label}"] = run(fa, splits, vmin, as_list)
            print(name, label, len(res[f"{name}/{label}"]["estimates"]), "estimates", flush=True)
    Path(out).write_text(json.dumps(res, indent=0, sort_keys=True))


def diff(a_path: str, b_path: str) -> int:
    import json

    a, b = json.loads(Path(a_path).read_text()), json.loads(Path(b_path).read_text())
    bad = 0
    for k in sorted(x for x in a if x != "edge"):
        same_e, same_s = a[k]["estimates"] == b[k]["estimates"], a[k]["stats"] == b[k]["stats"]
        bad += not (same_e and same_s)
        print(f"{k}: {len(a[k]['estimates'])} estimates {'identical' if same_e else 'DIFFER'}, "
              f"stats {'identical' if same_s else 'DIFFER'}")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    cmd = argv[0]
    if cmd == "profile":
        profile(argv[1], int(argv[2]), argv[3])
    elif cmd == "ways":
        ways(argv[1], [int(x) for x in argv[2].split(",")])
    elif cmd == "faults":
        faults(argv[1])
    elif cmd == "diff":
        return diff(argv[1], argv[2])
    return 0


if __name__ == "__main__":
    _tree_first()
    import logging

    logging.disable(logging.WARNING)
    args = sys.argv[1:]
    raise SystemExit(main([a for i, a in enumerate(args) if "--tree" not in (a, args[i - 1] if i else "")]))
