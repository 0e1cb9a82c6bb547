#!/usr/bin/env bash
# The training runs behind the shipped weights and the README's tables, as
# run on the 2-core machine (two queues side by side, one thread each), then
# the export of the shipped files and the model card (docs/models.md).
#
#   training/train_all.sh DATA RUNS      # e.g. data/full runs
set -euo pipefail
data=${1:?usage: train_all.sh DATA RUNS}
runs=${2:?usage: train_all.sh DATA RUNS}
py=${PYTHON:-python}
export OMP_NUM_THREADS=1 PYTHONWARNINGS=ignore

queue_a() {
    $py training/train_poseshape.py --data "$data" --out "$runs/poseshape" --epochs 40 --lr 1e-3
    $py training/train_parser.py --data "$data" --out "$runs/parser-t-shirt" \
        --garment-class t-shirt --epochs 15 --lr 1e-3
    $py training/train_parser.py --data "$data" --out "$runs/parser-pants" \
        --garment-class pants --epochs 6 --lr 1e-3
    $py training/train_parser.py --data "$data" --out "$runs/parser-body" \
        --garment-class body --epochs 1 --lr 3e-3 --max-samples 800
    for class in polo shirt; do
        $py training/train_parser.py --data "$data" --out "$runs/parser-$class" \
            --garment-class $class --epochs 15 --lr 1e-3
    done
    $py training/train_parser.py --data "$data" --out "$runs/parser-shorts" \
        --garment-class shorts --epochs 6 --lr 1e-3
}

queue_b() {
    for class in t-shirt polo shirt vest coat hoodie dress-shirt; do
        $py training/train_sizer.py --data "$data" --out "$runs/sizer-$class" \
            --garment-class $class --epochs 10 --lr 1e-3
    done
    # Lower garments come in more outfits per subject, so many more pairs.
    for class in pants shorts skirt; do
        $py training/train_sizer.py --data "$data" --out "$runs/sizer-$class" \
            --garment-class $class --epochs 5 --lr 1e-3 --max-samples 1000
    done
    # Table 1's comparison columns (not shipped).
    $py training/train_parser.py --data "$data" --out "$runs/parser-dense-t-shirt" \
        --garment-class t-shirt --preset parser-dense --epochs 5 --lr 1e-3
    $py training/train_parser.py --data "$data" --out "$runs/parser-fc-t-shirt" \
        --garment-class t-shirt --preset parser-fc --epochs 5 --lr 1e-3
}

mkdir -p "$runs"
queue_a > "$runs/queue_a.log" 2>&1 &
first=$!
queue_b > "$runs/queue_b.log" 2>&1 &
second=$!
wait $first
wait $second
# The polo parser's gate never opened (it is its cut-out; docs/models.md).
$py training/export_weights.py --runs "$runs" --data "$data" --hold parser-polo
