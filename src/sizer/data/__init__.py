"""Data: the released SIZER files, our own dataset format, and torch
datasets over it."""

from sizer.data.card import DataCard, data_card
from sizer.data.dataset import SizePairs, SizerDataset
from sizer.data.packing import PackHeader, PackSummary, pack, packed_ids, read_pack, unpack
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
    Manifest,
    Sample,
    SampleEntry,
    load_sample,
    read_manifest,
    read_sample,
    write_manifest,
    write_sample,
)
from sizer.data.synth import register_dataset, synthesize

__all__ = [
    "DataCard",
    "Manifest",
    "PackHeader",
    "PackSummary",
    "ParserArrays",
    "Sample",
    "SampleEntry",
    "SizePairs",
    "SizerDataset",
    "SizerPairs",
    "SizerRegistrations",
    "data_card",
    "load_parser_arrays",
    "load_registrations",
    "load_sample",
    "load_scan",
    "load_size_pairs",
    "pack",
    "packed_ids",
    "read_manifest",
    "read_pack",
    "read_sample",
    "register_dataset",
    "synthesize",
    "unpack",
    "write_manifest",
    "write_sample",
]
