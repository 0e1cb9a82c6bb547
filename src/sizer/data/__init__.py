"""Data: the released SIZER files, our own dataset format, and torch
datasets over it."""

from sizer.data.dataset import SizePairs, SizerDataset
from sizer.data.sizer_files import (
    ParserArrays,
    SizerPairs,
    SizerRegistrations,
    load_parser_arrays,
    load_registrations,
    load_scan,
    load_size_pairs,
)
from sizer.data.store import (
    SIZES,
    Manifest,
    SampleEntry,
    read_manifest,
    read_sample,
    write_manifest,
    write_sample,
)

__all__ = [
    "SIZES",
    "Manifest",
    "ParserArrays",
    "SampleEntry",
    "SizePairs",
    "SizerDataset",
    "SizerPairs",
    "SizerRegistrations",
    "load_parser_arrays",
    "load_registrations",
    "load_scan",
    "load_size_pairs",
    "read_manifest",
    "read_sample",
    "write_manifest",
    "write_sample",
]
