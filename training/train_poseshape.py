"""Train the poseshape task: `python training/train_poseshape.py --data DIR --out DIR --epochs N`
(see `--help`; the loop and its options live in `sizer.training`)."""

import sys

from sizer.cli.train import main

if __name__ == "__main__":
    sys.exit(main("poseshape"))
