"""Train the sizer task: `python training/train_sizer.py --data DIR --out DIR --epochs N`
(see `--help`; the loop and its options live in `sizer.training`)."""

import sys

from sizer.cli.train import main

if __name__ == "__main__":
    sys.exit(main("sizer"))
