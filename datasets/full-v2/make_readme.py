"""Write this folder's README.md from its packs and the data card of all of
them unpacked together.

    sizer data unpack datasets/full-v2/*.pack --out /tmp/full-v2-check --workers 2
    sizer data card /tmp/full-v2-check > /tmp/card.md
    python datasets/full-v2/make_readme.py datasets/full-v2 /tmp/card.md "Unpacking ... took ..." \
        [--code-note "why the changes listed leave the drapes alike" ...]

The third argument is the sentence on how long unpacking took (measured,
so written by whoever measured it); the code notes say, for the changes to
the sample-making code between the packs' commits that the README lists,
why they leave the drapes alike (give every earlier pack's notes again).
"""

from __future__ import annotations

import argparse
import itertools
import subprocess
from pathlib import Path

from sizer import body
from sizer.data import read_pack
from sizer.data.synth.generate import plan

HEADER = """# The `full` preset of generator v2, as packs

The synthetic dataset every network is to be trained on next: {total:,}
samples in the plan (100 subjects, each wearing every upper class once
with a drawn lower class, in 2 or 3 sizes round their chart size;
designs and cloths drawn per outfit; docs/dataset.md). It takes about 10
core-hours to drape, more than a working session has, so it is made in
runs that each add one pack here; a pack is never rewritten (history
keeps every byte), and every pack comes from one generator version.

**In so far: {done:,} of {total:,} samples** in {packs} pack(s),
{failed} failed, {missing:,} still to make.

| pack | samples | failed | size | per sample | generator commit | plan |
|---|---:|---:|---:|---:|---|---|
"""

BODY = """
Failed samples (the simulation blew up; logged with why, never retried):

{failed_lines}

## Using it

```sh
sizer data unpack datasets/full-v2/*.pack --out data/full-v2 --workers 2
sizer data card data/full-v2
```

{unpack_note} Everything that reads a dataset (`SizerDataset`,
`SizePairs`, `sizer eval`, training) then reads `data/full-v2`.

## Adding the next pack

On any machine with this checkout (`make build` first), in the background
while other work goes on; `--stop-after` leaves time to pack before the
machine goes:

```sh
nohup .venv/bin/sizer data synth --preset full --out /tmp/full-v2 \\
    --packs datasets/full-v2 --workers 2 --stop-after 150 > /tmp/full-v2.log 2>&1 &
# ... when it has stopped:
.venv/bin/sizer data pack /tmp/full-v2 -o datasets/full-v2/full-v2-seed0-{next_pack:03d}.pack \\
    --skip-packed datasets/full-v2 --workers 2
```

then unpack all packs, regenerate the card and this README
(`python datasets/full-v2/make_readme.py`, its docstring says how) and
commit the new pack with it. Packs must come from generator code that
drapes as the others' does (`git log` of `src/sizer/data/synth`,
`src/sizer/patterns`, `src/sizer/garments`): a change there that alters
the drapes means saying which packs it affects and whether they must be
remade. On a cluster: `--ray ADDRESS` or a SLURM array of `--shard i/n`
(docs/dataset.md, "Long runs").

## Data card of what is in

`sizer data card` of all packs unpacked together:

{card}
"""


DRAPE_CODE = ("src/sizer/data/synth", "src/sizer/patterns", "src/sizer/garments", "src/sizer/body")


def _same_drapes(commits: list[str]) -> str:
    """Whether the packs' generator commits (in pack order) drape alike: the
    files of the code that makes a sample (`DRAPE_CODE`) changed from each
    commit to the next, if any."""
    unique = list(dict.fromkeys(commits))
    if len(unique) < 2:
        return "One generator commit so far."
    changes = []
    for before, after in itertools.pairwise(unique):
        names = subprocess.run(
            ["git", "diff", "--name-only", before, after, "--", *DRAPE_CODE],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()
        if names:
            listed = ", ".join(f"`{name}`" for name in names)
            changes.append(f"- `{before[:7]}` → `{after[:7]}`: {listed}")
    if not changes:
        return (
            f"The code that makes a sample ({', '.join(f'`{path}`' for path in DRAPE_CODE)}) "
            "is the same at every generator commit above."
        )
    return "The code that makes a sample changed between the packs' commits in:\n\n" + "\n".join(
        changes
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("card", type=Path, help="`sizer data card` of all packs unpacked")
    parser.add_argument("unpack_note", help="how long unpacking all packs took, measured")
    parser.add_argument(
        "--code-note",
        action="append",
        default=[],
        help="why a change between the packs' commits leaves the drapes alike (repeatable; "
        "kept in the README with the changes)",
    )
    args = parser.parse_args()
    packs = sorted(args.folder.glob("*.pack"))
    rows, ids, failed = [], set(), {}
    for path in packs:
        header = read_pack(path)
        count, size = len(header.samples), path.stat().st_size
        ids |= {sample.entry.id for sample in header.samples}
        failed.update(header.failed)
        generator = header.generator
        rows.append(
            f"| `{path.name}` | {count} | {len(header.failed)} | {size / 1e6:.1f} MB | "
            f"{size / 1e3 / max(count, 1):.1f} KB | `{header.source.get('commit')}` | "
            f"{generator['preset']}, seed {generator['seed']}, generator v{generator['version']} |"
        )
    text_commits = _same_drapes([row.split("`")[3] for row in rows])
    if args.code_note:
        text_commits += "\n\n" + "\n\n".join(args.code_note)
    total = len(plan("full", 0, body.default_body()))
    failed_lines = "\n".join(
        f"- `{sample}`: {record['failed']}" for sample, record in sorted(failed.items())
    )
    text = HEADER.format(
        total=total,
        done=len(ids),
        packs=len(packs),
        failed=len(failed),
        missing=total - len(ids) - len(failed),
    )
    text += "\n".join(rows) + "\n\n" + text_commits + "\n"
    text += BODY.format(
        failed_lines=failed_lines or "- none so far",
        unpack_note=args.unpack_note,
        next_pack=len(packs) + 1,
        card=args.card.read_text().strip(),
    )
    (args.folder / "README.md").write_text(text)


if __name__ == "__main__":
    main()
