"""Command line: ``sphkit run [SCENE]``, ``sphkit plugins``, ``sphkit scenes``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _parse_set(items):
    out = {}
    for it in items or []:
        if "=" not in it:
            raise SystemExit(f"--set expects KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            v = json.loads(v)
        except json.JSONDecodeError:
            pass
        out[k] = v
    return out


def _format_validation(e) -> str:
    lines = []
    for err in e.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "(scene)"
        lines.append(f"  {loc}: {err['msg']}")
    return "invalid scene:\n" + "\n".join(lines)


def cmd_run(args) -> int:
    from pydantic import ValidationError

    from .runner import run_scene
    from .scene import load_scene

    try:
        scene = load_scene(args.scene, _parse_set(args.set))
    except ValidationError as e:
        print(_format_validation(e), file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.out:
        scene.output.dir = args.out
    if args.end_time:
        scene.end_time = args.end_time
    stats = run_scene(scene, progress=not args.quiet, threads=args.threads)
    print(json.dumps({k: v for k, v in stats.items() if k != "timers_s"}, indent=1))
    print("time per phase [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in stats["timers_s"].items()))
    return 0 if stats.get("ok", True) else 1


def cmd_plugins(args) -> int:
    from .plugins import get_registry

    reg = get_registry()
    rows = [(e.kind, e.name, e.cls.__module__ + "." + e.cls.__qualname__, e.source, e.cls.reference)
            for e in reg.entries()]
    w = [max(len(r[k]) for r in rows) for k in range(3)]
    for r in rows:
        print(f"{r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[3]}  [{r[4]}]")
        if args.verbose:
            print(f"    {r[2]}")
            cls = reg.get(r[0], r[1])
            for fname, f in cls.model_fields.items():
                print(f"    - {fname} = {f.default!r}: {f.description or ''}")
    return 0


def cmd_scenes(args) -> int:
    from .scene import builtin_scenes

    for s in builtin_scenes():
        print(s)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="sphkit", description="sphkit: plugin framework of SPH schemes")
    sub = ap.add_subparsers(dest="cmd")
    r = sub.add_parser("run", help="run a scene (default: the coarse multi-phase dam break)")
    r.add_argument("scene", nargs="?", default="dam-break", help="scene file (.toml/.yaml) or built-in name")
    r.add_argument("--out", help="output directory (overrides output.dir)")
    r.add_argument("--end-time", type=float, help="simulated end time [s]")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scene field, e.g. --set dx=0.01 --set scheme.kernel=wendland-c2")
    r.add_argument("--threads", type=int, help="numba threads (default: all cores)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.set_defaults(fn=cmd_run)
    p = sub.add_parser("plugins", help="list installed methods and where they came from")
    p.add_argument("-v", "--verbose", action="store_true", help="show parameters")
    p.set_defaults(fn=cmd_plugins)
    s = sub.add_parser("scenes", help="list built-in scenes")
    s.set_defaults(fn=cmd_scenes)
    args = ap.parse_args(argv)
    if not getattr(args, "fn", None):
        ap.print_help()
        return 0
    return args.fn(args)


if __name__ == "__main__":
    sys.exit(main())
