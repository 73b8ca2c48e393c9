"""``hp``: the package's command line (one command, several subcommands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _stand(args: argparse.Namespace) -> int:
    from humanoid_primitives.stand_demo import stand

    summary = stand(args.duration, args.picture)
    print("humanoid_primitives: standing in the simulator (headless)")
    for line in summary.lines():
        print("  " + line)
    if args.picture is not None:
        print(f"  picture          {args.picture}")
    return 1 if summary.fell else 0


def _urdf(args: argparse.Namespace) -> int:
    from humanoid_primitives import paths
    from humanoid_primitives.core.anthropometry import build_humanoid_urdf

    target = Path(args.output) if args.output else paths.urdf_path()
    paths.write_atomically(target, build_humanoid_urdf().encode())
    print(f"wrote {target}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hp", description="humanoid_primitives: walking from learned motion primitives"
    )
    sub = parser.add_subparsers(dest="command", required=True)

    stand = sub.add_parser("stand", help="stand in the simulator (headless), print a summary, write a picture")
    stand.add_argument("--duration", type=float, default=5.0, help="seconds of sim time (default 5)")
    stand.add_argument("--picture", type=Path, default=Path("stand.png"), help="PNG to write (default stand.png)")
    stand.set_defaults(run=_stand)

    urdf = sub.add_parser("urdf", help="regenerate urdf/humanoid.urdf from the anthropometric table")
    urdf.add_argument("--output", help="write here instead of the package's urdf/humanoid.urdf")
    urdf.set_defaults(run=_urdf)

    from humanoid_primitives import introspection

    introspection.add_arguments(sub)
    for name in ("topic", "node"):
        sub.choices[name].set_defaults(run=introspection.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
