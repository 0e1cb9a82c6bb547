#!/usr/bin/env bash
# The training runs behind the shipped weights and the README's tables, as
# run on the 2-core machine (two queues side by side, one thread each), then
# the export of the shipped files and the model card (docs/models.md).
#
#   training/train_all.sh DATA RUNS [all|parsers|others]   # e.g. data/full runs
#
# "parsers" is every ParserNet run (and the FC baseline), "others" the
# regressors and the SizerNets; the export always packs every run in RUNS.
set -euo pipefail
data=${1:?usage: train_all.sh DATA RUNS [all|parsers|others]}
runs=${2:?usage: train_all.sh DATA RUNS [all|parsers|others]}
part=${3:-all}
py=${PYTHON:-python}
export OMP_NUM_THREADS=1 PYTHONWARNINGS=ignore

parser() {  # CLASS [OPTIONS...]: the local ParserNet preset (12 epochs, 1e-3, cosine)
    local class=$1
    shift
    $py training/train_parser.py --data "$data" --out "$runs/parser-$class" \
        --garment-class "$class" "$@"
}

# Lower garments come in more outfits per subject, so 2.4 times the items:
# 5 epochs are as many steps as the upper garments' 12.
parsers_a() {
    for class in t-shirt coat hoodie vest; do parser $class; done
    parser pants --epochs 5
    # After the regressors: the body network learns on their smooth body.
    parser body --preset parser-body --regressors "$runs/poseshape/checkpoint.pt"
}

parsers_b() {
    for class in polo shirt dress-shirt; do parser $class; done
    for class in shorts skirt; do parser $class --epochs 5; done
    # Table 1's comparison columns (not shipped).
    $py training/train_parser.py --data "$data" --out "$runs/parser-dense-t-shirt" \
        --garment-class t-shirt --preset parser-dense
    $py training/train_parser.py --data "$data" --out "$runs/parser-fc-t-shirt" \
        --garment-class t-shirt --preset parser-fc
}

others_a() {
    $py training/train_poseshape.py --data "$data" --out "$runs/poseshape" --epochs 40 --lr 1e-3
}

others_b() {
    for class in t-shirt polo shirt vest coat hoodie dress-shirt; do
        $py training/train_sizer.py --data "$data" --out "$runs/sizer-$class" \
            --garment-class $class --epochs 10 --lr 1e-3
    done
    for class in pants shorts skirt; do
        $py training/train_sizer.py --data "$data" --out "$runs/sizer-$class" \
            --garment-class $class --epochs 5 --lr 1e-3 --max-samples 1000
    done
}

queue_a() {
    if [[ $part != parsers ]]; then others_a; fi
    if [[ $part != others ]]; then parsers_a; fi
}

queue_b() {
    if [[ $part != parsers ]]; then others_b; fi
    if [[ $part != others ]]; then parsers_b; fi
}

case $part in all | parsers | others) ;; *)
    echo "train_all.sh: PART must be all, parsers or others, got '$part'" >&2
    exit 2
    ;;
esac
mkdir -p "$runs"
queue_a > "$runs/queue_a.log" 2>&1 &
first=$!
queue_b > "$runs/queue_b.log" 2>&1 &
second=$!
wait $first
wait $second
# No W M can follow a skirt between the legs (docs/models.md): not shipped.
$py training/export_weights.py --runs "$runs" --data "$data" --hold parser-skirt
