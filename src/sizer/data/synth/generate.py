"""The synthetic SIZER dataset: plan, shard, drape in worker processes,
resume, and write the manifest.

A plan is a deterministic function of the preset and the seed: subjects
from the body model's shape distribution (small pose jitter around the
A-pose), each wearing outfits of an upper and a lower garment in two or
three consecutive sizes. The held-out split follows the paper: all samples
of unseen subjects, plus one size of some outfits of the others (unseen
sizes of seen subjects).

Two generators: version 1 drapes each size as a scaled copy of a surface
cut from the wearer's body (`outfit.dress`); version 2 sews garments from
their size tables' patterns (`sewn.dress_sewn`), the same for every
wearer, and gives each subject the sizes round the one its body's
measurements pick from the size table (`chart_size`).
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np

from sizer._atomic import remove_stale
from sizer.data.store import (
    Manifest,
    SampleEntry,
    open_sample,
    read_manifest,
    read_timings,
    write_manifest,
    write_sample,
)
from sizer.data.synth.drape import FAST, DrapeSettings
from sizer.data.synth.outfit import Outfit, dress
from sizer.data.synth.sewing import (
    SEWING,
    SewingSettings,
    SimulationFailedError,
    SimulationOverBudgetError,
)
from sizer.data.synth.sewn import dress_sewn
from sizer.data.synth.workers import imap_unordered
from sizer.garments import GARMENT_CLASSES, spec
from sizer.patterns.sizes import chart_size
from sizer.sizes import SIZES

__all__ = ["GENERATOR_VERSION", "PRESETS", "Preset", "arm_gap", "plan", "synthesize"]

logger = logging.getLogger(__name__)

GENERATOR_VERSION = "2"  # the newest; each preset names its own
JITTERED_JOINTS = (
    "spine1",
    "spine2",
    "spine3",
    "neck",
    "left_shoulder",
    "right_shoulder",
    "left_hip",
    "right_hip",
)
POSE_JITTER = 0.03  # rad, standard deviation
# Generator v2 also varies how each subject stands: arms raised or lowered
# from the A-pose by up to 10°, legs apart or together by up to 3° each.
ARM_RANGE = np.radians(10.0)
STANCE_RANGE = np.radians(3.0)
# ... and then raises both arms, in steps, until the middle of each upper
# arm is this far from the torso: a top's start cannot pass between an arm
# and a torso that (nearly) touch, and on heavy subjects its cloth came out
# tangled round the arms (a 99th percentile edge stretch of 5x) or creased
# across the chest; 10° more cleared both on the sewn trial's heaviest one.
ARM_GAP = 0.045  # m
ARM_STEP = np.radians(2.0)
ARM_LIMIT = np.radians(20.0)  # the most an arm is raised for the gap
# The coat's mid-thigh hem closes around each leg, so over a skirt (one tube
# round both thighs) it would have to pass through the skirt between the legs.
INCOMPATIBLE = {("coat", "skirt")}


@dataclass(frozen=True)
class Preset:
    """Attributes:
    subjects: how many people.
    upper, lower: garment classes; every subject wears each upper class once,
        with a lower class drawn for it.
    sizes: how many consecutive sizes each outfit comes in (2 or 3 each,
        drawn, when a tuple).
    test_subjects: share of subjects held out entirely.
    test_sizes: share of the other subjects' outfits that hold one size
        out (the paper's "unseen garment size for seen subjects").
    scans: whether samples get a scan-like mesh (`scan/vertices`,
        `scan/faces`, about 0.7 MB each).
    version: the generator ("1": scaled body cuts, "2": sewn patterns).
    variation: generator v2: draw each outfit's design (fit, length,
        sleeve, flare) and cloth (`sizer.patterns.design`,
        `sizer.data.synth.fabric`); off, every garment is the regular design
        in the default cloth.
    """

    name: str
    subjects: int
    upper: tuple[str, ...]
    lower: tuple[str, ...]
    sizes: tuple[int, ...]
    test_subjects: float
    test_sizes: float
    scans: bool = False
    settings: DrapeSettings = FAST
    version: str = GENERATOR_VERSION
    sewing: SewingSettings = SEWING
    variation: bool = False


PRESETS = {
    "tiny": Preset(
        "tiny",
        subjects=3,
        upper=("t-shirt",),
        lower=("pants",),
        sizes=(3,),
        test_subjects=0.34,
        test_sizes=1.0,
        scans=True,
    ),
    "full": Preset(
        "full",
        subjects=100,
        upper=tuple(c for c in GARMENT_CLASSES if spec(c).layer == "upper"),
        lower=tuple(c for c in GARMENT_CLASSES if spec(c).layer == "lower"),
        sizes=(2, 3),
        test_subjects=0.1,
        test_sizes=0.25,
        variation=True,
    ),
}


def _preset(name: str) -> Preset:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    return PRESETS[name]


def plan(preset: str, seed: int, body: Any) -> list[tuple[SampleEntry, Outfit]]:
    """Every sample of a preset, in a fixed order, from `seed`."""
    rules = _preset(preset)
    rng = np.random.default_rng(seed)
    split_rng = np.random.default_rng([seed, 1])
    # A stream of its own too: v1's plans stay as they were.
    stance_rng = np.random.default_rng([seed, 2])
    variation_rng = np.random.default_rng([seed, 3])
    betas = body.sample_betas(rules.subjects, seed=seed).double().cpu().numpy()
    held_out_subjects = set(
        rng.permutation(rules.subjects)[
            : max(1, round(rules.test_subjects * rules.subjects))
        ].tolist()
    )
    jittered = [body.joint_names.index(name) for name in JITTERED_JOINTS]
    measured = _measure_subjects(body, betas) if rules.version != "1" else []
    samples = []
    for index in range(rules.subjects):
        subject = f"s{index:03d}"
        pose = np.zeros((body.num_joints, 3))
        pose[jittered] = rng.normal(0.0, POSE_JITTER, (len(jittered), 3))
        if rules.version != "1":
            pose += _stance(body, stance_rng)
            pose = _arms_clear(body, betas[index], pose)
        for upper in rules.upper:
            lowers = [c for c in rules.lower if (upper, c) not in INCOMPATIBLE]
            lower = lowers[int(rng.integers(len(lowers)))]
            count = int(rng.choice(rules.sizes))
            first = int(rng.integers(0, len(SIZES) - count + 1))
            if rules.version == "1":
                windows = {name: SIZES[first : first + count] for name in (upper, lower)}
            else:
                # Sizes round each garment's chart size, as a shopper tries them.
                windows = {
                    name: _window(chart_size(name, measured[index]), count)
                    for name in (upper, lower)
                }
            held_out = int(rng.integers(count))
            # One design and cloth per outfit, shared by all its sizes.
            variation = int(variation_rng.integers(2**31)) if rules.variation else None
            # A stream of its own, so the split leaves every other draw
            # (and so every sample) as it is.
            holds_size_out = split_rng.random() < rules.test_sizes
            for position in range(count):
                garments = {name: windows[name][position] for name in (upper, lower)}
                size = garments[upper]
                test = index in held_out_subjects or (holds_size_out and position == held_out)
                sample_id = f"{subject}_{upper}-{size}_{lower}-{garments[lower]}"
                sample_seed = int(rng.integers(2**31))
                entry = SampleEntry(
                    id=sample_id,
                    subject=subject,
                    garments=garments,
                    split="test" if test else "train",
                    file=f"samples/{sample_id}.npz",
                    seed=sample_seed,
                )
                samples.append(
                    (
                        entry,
                        Outfit(
                            subject, betas[index], pose.copy(), garments, sample_seed, variation
                        ),
                    )
                )
    return samples


def _stance(body: Any, rng: np.random.Generator) -> np.ndarray:
    """Axis-angle (J, 3) added to the A-pose: both arms raised by one angle,
    both legs spread by another, about the body's forward axis (-y)."""
    arms = rng.uniform(-ARM_RANGE, ARM_RANGE)
    legs = rng.uniform(-STANCE_RANGE, STANCE_RANGE)
    pose = _raise_arms(body, np.zeros((body.num_joints, 3)), arms)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # As for the arms: `legs` > 0 spreads both.
        pose[body.joint_names.index(f"{side}_hip"), 1] -= sign * legs
    return pose


def _raise_arms(body: Any, pose: np.ndarray, angle: float) -> np.ndarray:
    """`pose` (J, 3) with both arms raised by `angle` (rad) about the body's
    forward axis (-y)."""
    raised = pose.copy()
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # About y, a negative angle turns the left arm up (and the left leg
        # out), mirrored on the right.
        raised[body.joint_names.index(f"{side}_shoulder"), 1] -= sign * angle
    return raised


def arm_gap(body: Any, betas: np.ndarray, pose: np.ndarray) -> float:
    """The smaller over both arms of the distance (m) from the middle of the
    upper arm (40-60 % of the way from shoulder to elbow) to the torso and
    hips of the posed body."""
    import torch

    from sizer.body import REGIONS
    from sizer.geometry import MeshBVH

    with torch.no_grad():
        out = body(
            torch.tensor(betas[None], dtype=body.template.dtype),
            torch.tensor(pose[None], dtype=body.template.dtype),
        )
    vertices = out.vertices[0].double().cpu().numpy()
    joints = out.joints[0].double().cpu().numpy()
    labels = body.region_labels.cpu().numpy()
    faces = body.faces.cpu().numpy()
    trunk = np.isin(labels, [REGIONS.index("torso"), REGIONS.index("hips")])
    bvh = MeshBVH(vertices, faces[trunk[faces].all(axis=1)])
    arm = vertices[labels == REGIONS.index("upper_arm")]
    gap = np.inf
    for side, other in (("left", "right"), ("right", "left")):
        shoulder = joints[body.joint_names.index(f"{side}_shoulder")]
        elbow = joints[body.joint_names.index(f"{side}_elbow")]
        bone = elbow - shoulder
        along = (arm - shoulder) @ bone / (bone @ bone)
        # This arm's vertices: nearer its own shoulder than the other.
        far_side = joints[body.joint_names.index(f"{other}_shoulder")]
        this_side = np.linalg.norm(arm - shoulder, axis=1) < np.linalg.norm(arm - far_side, axis=1)
        middle = arm[this_side & (along >= 0.4) & (along < 0.6)]
        if len(middle):
            gap = min(gap, float(bvh.closest_points(middle).distances.min()))
    return gap


def _arms_clear(body: Any, betas: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """`pose` with both arms raised by `ARM_STEP`s until `arm_gap` reaches
    `ARM_GAP` (by `ARM_LIMIT` at most); unchanged where it already does."""
    raised = 0.0
    while arm_gap(body, betas, pose) < ARM_GAP and raised < ARM_LIMIT - 1e-9:
        pose = _raise_arms(body, pose, ARM_STEP)
        raised += ARM_STEP
    return pose


def _window(chart: str, count: int) -> tuple[str, ...]:
    """`count` consecutive sizes centred on `chart`, moved inside S..XL."""
    first = min(max(SIZES.index(chart) - (count - 1) // 2, 0), len(SIZES) - count)
    return SIZES[first : first + count]


def _measure_subjects(body: Any, betas: np.ndarray) -> list[Any]:
    import torch

    from sizer.body import measure

    with torch.no_grad():
        out = body(torch.tensor(betas, dtype=body.template.dtype))
    return [
        measure(out.vertices[i], body.faces, out.joints[i], body.joint_names, body.region_labels)
        for i in range(len(betas))
    ]


def _is_complete(path: Path) -> bool:
    """A sample file that exists and reads whole (atomic writes make half
    files impossible, but a disk or a copy can damage one; it is remade)."""
    if not path.is_file():
        return False
    try:
        arrays = open_sample(path)  # every member, so a bad CRC counts too
    except ValueError:
        return False
    return "registration" in arrays and "meta" in arrays


_WORKER: dict[str, Any] = {}


def _die_with(parent: int) -> None:
    """End this worker when the generator that started it dies, however it
    dies (a SIGKILL runs no cleanup, and an orphan would drape on for
    hours): Linux sends the signal asked for here; elsewhere the workers
    end when the pool's pipe closes."""
    if sys.platform.startswith("linux"):
        set_parent_death_signal = 1  # PR_SET_PDEATHSIG
        ctypes.CDLL(None, use_errno=True).prctl(set_parent_death_signal, signal.SIGKILL)
    if os.getppid() != parent:  # it died before the request was made
        os._exit(1)


def _start_worker(parent: int) -> None:
    _die_with(parent)
    _one_thread_worker()


def _one_thread_worker() -> None:
    # One core per worker: the simulator is single-threaded on the CPU and
    # the workers are the parallelism.
    os.environ["RAYON_NUM_THREADS"] = "1"
    import torch

    from sizer import body

    torch.set_num_threads(1)
    _WORKER["body"] = body.default_body()


T = TypeVar("T")


class Made(NamedTuple):
    """What became of one sample of the plan."""

    id: str
    seconds: float  # wall time
    failed: str | None = None  # why its simulation failed (deterministic: not retried)
    # why it stopped short (machine load, a fault in the code): the next run remakes it
    unfinished: str | None = None


def _drape(job: tuple[str, SampleEntry, Outfit, Preset, str]) -> tuple[Made, dict[str, Any] | None]:
    """One sample's arrays (None when its simulation failed) and its record."""
    _, entry, outfit, rules, device = job
    if "body" not in _WORKER:  # a Ray worker: set up on its first task
        _one_thread_worker()
    started = time.perf_counter()
    if rules.version == "1":
        arrays, _ = dress(_WORKER["body"], outfit, rules.settings, scan=rules.scans)
    else:
        try:
            arrays, _ = dress_sewn(
                _WORKER["body"], outfit, rules.sewing, scan=rules.scans, device=device
            )
        except SimulationOverBudgetError as error:
            # Wall time depends on what else the machine runs, so this says
            # nothing about the sample: it stays unlogged and a rerun tries it.
            logger.warning("%s: not finished, %s; the next run remakes it", entry.id, error)
            return Made(entry.id, time.perf_counter() - started, unfinished=str(error)), None
        except SimulationFailedError as error:
            # Deterministic: the same seed fails the same way, so it is
            # logged once and left out rather than written half-draped.
            logger.warning("%s: left out, %s", entry.id, error)
            return Made(entry.id, time.perf_counter() - started, failed=str(error)), None
        except Exception as error:
            # A fault in the sample-making code, not the simulation: the run
            # goes on with the other samples (one sample's fault ended a
            # two-hour run), and the sample stays unlogged, so the run after
            # the fix makes it.
            logger.error("%s: not made, %r", entry.id, error, exc_info=True)
            unfinished = f"{type(error).__name__}: {error}"
            return Made(entry.id, time.perf_counter() - started, unfinished=unfinished), None
    return Made(entry.id, time.perf_counter() - started), arrays


def _make(job: tuple[str, SampleEntry, Outfit, Preset, str]) -> Made:
    """Drape one sample and write it (in a worker process)."""
    made, arrays = _drape(job)
    if arrays is not None:
        write_sample(job[0], job[1], arrays)
    return made


def _written(
    root: Path, entries: dict[str, SampleEntry], item: tuple[Made, dict[str, Any] | None]
) -> Made:
    """A sample a Ray task draped, written here (atomically) by the driver."""
    made, arrays = item
    if arrays is not None:
        write_sample(root, entries[made.id], arrays)
    return made


def _log_timings(root: Path, results: Iterator[Made]) -> None:
    """Append each sample's wall time (and why it failed, if it did) to
    `timings.jsonl` (`sizer.data.store.read_timings`; kept outside the
    checksummed samples; the data card reads it). An unfinished sample is
    not logged: it is neither made nor failed."""
    with open(root / "timings.jsonl", "a") as log:
        for made in results:
            if made.unfinished is not None:
                continue
            record: dict[str, Any] = {"id": made.id, "seconds": round(made.seconds, 3)}
            if made.failed is not None:
                record["failed"] = made.failed
            log.write(json.dumps(record) + "\n")
            log.flush()


def _progress(iterable: Iterator[T], total: int, desc: str = "draping") -> Iterator[T]:
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm ships with sizer; this only guards odd installs
        yield from iterable
        return
    yield from tqdm(iterable, total=total, desc=desc, unit="sample", smoothing=0.1)


def _packed(
    folder: str | os.PathLike[str] | None, preset: str, seed: int, version: str
) -> set[str]:
    """The ids held in the packs of `folder` (ValueError for a pack of
    another plan: its ids would name other samples)."""
    if folder is None:
        return set()
    from sizer.data.packing import packed_ids, read_pack

    wanted = {"version": version, "preset": preset, "seed": seed}
    for path in sorted(Path(folder).glob("*.pack")):
        generator = read_pack(path).generator
        found = {key: generator.get(key) for key in wanted}
        if found != wanted:
            raise ValueError(f"{path}: a pack of {found}, not of {wanted}")
    return packed_ids(folder)


def synthesize(
    out: str | os.PathLike[str],
    preset: str = "tiny",
    seed: int = 0,
    workers: int = 1,
    shard: tuple[int, int] = (0, 1),
    device: str = "cpu",
    packs: str | os.PathLike[str] | None = None,
    stop_after: float | None = None,
    ray: str | None = None,
) -> Manifest:
    """Generate (or finish generating) a synthetic dataset in `out`.

    Args:
        out: the dataset directory (created).
        preset: "tiny" (minutes; tests and the demo) or "full".
        seed: fixes subjects, sizes, splits and every random choice.
        workers: worker processes.
        shard: `(i, n)`: make only every n-th sample starting at i, so n
            machines or runs can share the work.
        device: where generator v2 simulates: "cpu" or a CUDA device
            ("cuda", "cuda:0"); v1 always runs on the CPU.
        packs: a folder of packs (`sizer.data.packing`): the samples they
            hold (and the failed ones they list) count as done.
        stop_after: minutes after which no new sample starts; those in
            flight are finished and the manifest written, so a run can be
            packed before its machine goes away.
        ray: run the samples as tasks on a Ray cluster at this address
            ("" for a local instance of `workers` CPUs; the `cluster`
            extra), one task per sample, retried when its worker dies;
            this process writes every result.

    Samples already in `out` are kept (a rerun resumes); each new one is
    written atomically. The manifest lists every finished sample of the
    plan, whichever run made it. A sample whose simulation blew up
    (`SimulationFailedError`) is logged as failed in `timings.jsonl` and not
    tried again by a rerun (it is deterministic); delete its line there to
    retry it after changing the generator. A garment over its wall-time
    budget (`SimulationOverBudgetError`: a loaded machine) is not logged, so
    a rerun tries its sample again.
    """
    from sizer import body

    rules = _preset(preset)
    index, count = shard
    if not (
        isinstance(index, int) and isinstance(count, int) and count >= 1 and 0 <= index < count
    ):
        raise ValueError(f"shard: expected (i, n) with 0 <= i < n, got {shard!r}")
    if workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    root = Path(out)
    if (root / "manifest.json").is_file():
        # Version, preset and seed fix the plan (and the preset the
        # settings); samples of two plans must not mix in one directory.
        existing = read_manifest(root).generator
        wanted = {"version": rules.version, "preset": preset, "seed": seed}
        found = {key: existing.get(key) for key in wanted}
        if found != wanted:
            raise ValueError(
                f"{root}: holds a dataset generated with {found}, not {wanted}; "
                "use another directory"
            )
    root.mkdir(parents=True, exist_ok=True)
    # Temporary files of a killed run (never renamed into place); those of a
    # shard running beside this one stay.
    remove_stale(root / "samples")
    model = body.default_body()
    samples = plan(preset, seed, model)
    mine = [item for position, item in enumerate(samples) if position % count == index]
    failed = read_timings(root).failed
    packed = _packed(packs, preset, seed, rules.version)
    todo = [
        (str(root), entry, outfit, rules, device)
        for entry, outfit in mine
        if entry.id not in failed and entry.id not in packed and not _is_complete(root / entry.file)
    ]
    logger.info(
        "%s: %d samples in the plan, %d in this shard, %d in packs, %d to make (%d failed before)",
        preset,
        len(samples),
        len(mine),
        sum(entry.id in packed for entry, _ in mine),
        len(todo),
        sum(entry.id in failed for entry, _ in mine),
    )
    if todo:
        deadline = None if stop_after is None else time.monotonic() + 60.0 * stop_after

        def stop() -> bool:
            return deadline is not None and time.monotonic() > deadline

        if ray is not None:
            from sizer.data.synth.cluster import ray_imap

            draped = ray_imap(_drape, todo, address=ray or None, cpus=workers, stop=stop)
            entries = {job[1].id: job[1] for job in todo}
            made: Iterator[Made] = (_written(root, entries, item) for item in draped)
        else:
            # Always in fresh worker processes with one thread each, so that a
            # sample is the same bytes whatever the worker count (threaded float
            # sums differ in the last bit, and the simulation amplifies that).
            made = imap_unordered(_make, todo, workers, _start_worker, stop)
        _log_timings(root, _progress(made, len(todo)))
        if stop():
            logger.info("%s: stopped after %.0f minutes", root, stop_after)
    from sizer.garments.template import body_fingerprint

    generator = {
        "version": rules.version,
        "preset": preset,
        "seed": seed,
        "scans": rules.scans,
        "settings": asdict(rules.settings if rules.version == "1" else rules.sewing),
    }
    return write_manifest(
        root, f"default:{body_fingerprint(model)}", generator, [entry for entry, _ in samples]
    )
