"""The paper's Tables 1 and 2 on a dataset's held-out split, the same as
`sizer eval`:

    python training/evaluate.py --data data/full --out tables --models runs [--pretrained]

(see `--help`; the evaluation lives in `sizer.evaluation`).
"""

import sys

from sizer.cli import main

if __name__ == "__main__":
    sys.exit(main(["eval", *sys.argv[1:]]))
