//! The mesh readers' mutation fuzzer, for long runs (`make fuzz`; `cargo
//! test` runs 200,000 cases of the same). Cases that fail are written to
//! `--out` with what went wrong, to be added to `fuzz/corpus` once fixed.
//!
//!     cargo run --release --example fuzz_readers -- --cases 2000000 --seed 7

use std::path::PathBuf;
use std::time::Instant;

use sizer::io::fuzz::{Kind, read_seeds, run};

fn main() -> std::io::Result<()> {
    let mut cases = 1_000_000usize;
    let mut seed = 0u64;
    let mut corpus = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus"));
    let mut out = PathBuf::from("fuzz/failures");
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().unwrap_or_default();
        match flag.as_str() {
            "--cases" => cases = value.parse().expect("--cases N"),
            "--seed" => seed = value.parse().expect("--seed S"),
            "--corpus" => corpus = value.into(),
            "--out" => out = value.into(),
            _ => panic!("unknown option {flag}; expected --cases, --seed, --corpus or --out"),
        }
    }
    let seeds = read_seeds(&corpus)?;
    let started = Instant::now();
    // In rounds, so progress shows and each round has its own seed.
    let rounds = cases.div_ceil(100_000);
    let mut failures = 0;
    let (mut parsed, mut refused) = (0, 0);
    for round in 0..rounds {
        let count = (cases - round * 100_000).min(100_000);
        let report = run(&seeds, count, seed.wrapping_add(round as u64));
        parsed += report.parsed;
        refused += report.refused;
        for (kind, bytes, why) in &report.failures {
            std::fs::create_dir_all(&out)?;
            let suffix = if *kind == Kind::Obj { "obj" } else { "ply" };
            let name = out.join(format!("failure-{failures}.{suffix}"));
            std::fs::write(&name, bytes)?;
            std::fs::write(name.with_extension("txt"), why)?;
            failures += 1;
        }
        eprintln!(
            "{} cases, {parsed} parsed, {refused} refused, {failures} failures, {:.0} s",
            parsed + refused + failures,
            started.elapsed().as_secs_f64()
        );
    }
    if failures > 0 {
        eprintln!("failing cases are in {}", out.display());
        std::process::exit(1);
    }
    Ok(())
}
