"""Choose the frozen AFP agent's action precision ([eval] afp_precision) on validation seeds.

    python -m bench.precision [--config pipelines/paper.toml] [--episodes 100] [1 2 3 4 6]

`python -m bench.frozen afp_precision ...`: plays a trained run's AFP models (every training
run), frozen, on the first `--episodes` validation seeds of each scenario at each precision.
"""

from __future__ import annotations

import argparse

from bench import frozen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="pipelines/paper.toml")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("precisions", nargs="*", type=float, default=[1, 2, 3, 4, 6])
    args = parser.parse_args()
    print(frozen.table(args.config, "afp_precision", args.precisions, {}, args.episodes))


if __name__ == "__main__":
    main()
