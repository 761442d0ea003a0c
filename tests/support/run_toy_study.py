"""``locomotor optimize`` with the toy experiment registered: python run_toy_study.py ARGS..."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locomotor.cli import main  # noqa: E402
from locomotor.experiments.registry import register  # noqa: E402
from support.optimize_toy import SPEC  # noqa: E402

if __name__ == "__main__":
    register(SPEC)
    sys.exit(main(["optimize", *sys.argv[1:]]))
