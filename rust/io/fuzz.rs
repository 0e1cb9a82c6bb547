//! A dependency-free mutation fuzzer for the mesh readers (cargo-fuzz needs
//! a nightly toolchain, which a fresh machine here does not have).
//!
//! Each case is a seed file mutated one to four times: bit flips, bytes and
//! tokens that have broken readers before (huge counts, negative indices,
//! NaN, lone CRs, a byte-order mark, NULs), deleted, duplicated and spliced
//! ranges, numbers in the header replaced, truncation. A case passes when
//! the reader returns a mesh whose invariants hold (indices in range,
//! finite values) or an error naming the file; a panic, a broken invariant
//! or an error without the file's name is a failure. An abort (a failed
//! allocation) ends the process, so a run that finishes had none.

use std::panic::{AssertUnwindSafe, catch_unwind};

use super::{MeshData, parse_obj, parse_ply};

/// Which reader a seed file is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    Obj,
    Ply,
}

impl Kind {
    /// From a file name's suffix.
    pub fn of(name: &str) -> Option<Kind> {
        let lower = name.to_ascii_lowercase();
        if lower.ends_with(".obj") {
            Some(Kind::Obj)
        } else if lower.ends_with(".ply") {
            Some(Kind::Ply)
        } else {
            None
        }
    }
}

/// SplitMix64, so that a case is reproducible from the run's seed.
pub struct Random(u64);

impl Random {
    pub fn new(seed: u64) -> Self {
        Random(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..bound` (`bound` > 0).
    pub fn below(&mut self, bound: usize) -> usize {
        (self.next_u64() % bound as u64) as usize
    }
}

const BYTES: &[u8] = b"\0\xff\n\r \t-/.9e+";
const TOKENS: &[&[u8]] = &[
    b"4294967295",
    b"18446744073709551615",
    b"2147483648",
    b"-2147483649",
    b"-1",
    b"0",
    b"nan",
    b"inf",
    b"1e39",
    b"-1e300",
    b"\r",
    b"\xef\xbb\xbf",
    b"\0",
    b"//",
    b"/",
    b"f 1 2 3\n",
    b"v 1 2 3\n",
    b"element vertex 99999999\n",
    b"property list uint uint vertex_indices\n",
    b"\xff\xff\xff\xff",
];

/// One mutation of `input`; `corpus` supplies splice partners.
fn mutate_once(input: &[u8], corpus: &[Vec<u8>], random: &mut Random) -> Vec<u8> {
    let mut bytes = input.to_vec();
    let length = bytes.len();
    let at = if length == 0 { 0 } else { random.below(length) };
    match random.below(8) {
        0 if length > 0 => bytes[at] ^= 1 << random.below(8),
        1 if length > 0 => bytes[at] = BYTES[random.below(BYTES.len())],
        2 if length > 0 => {
            let end = (at + 1 + random.below(16)).min(length);
            bytes.drain(at..end);
        }
        3 if length > 0 => {
            let end = (at + 1 + random.below(32)).min(length);
            let copy = bytes[at..end].to_vec();
            let to = random.below(length + 1);
            bytes.splice(to..to, copy);
        }
        4 => {
            let token = TOKENS[random.below(TOKENS.len())];
            bytes.splice(at..at, token.iter().copied());
        }
        5 => {
            // Replace one run of digits (a count, an index, a coordinate).
            let runs: Vec<(usize, usize)> = digit_runs(&bytes);
            if !runs.is_empty() {
                let (start, end) = runs[random.below(runs.len())];
                let token = TOKENS[random.below(10)];
                bytes.splice(start..end, token.iter().copied());
            }
        }
        6 if !corpus.is_empty() => {
            let other = &corpus[random.below(corpus.len())];
            let from = random.below(other.len() + 1);
            bytes.truncate(at);
            bytes.extend_from_slice(&other[from..]);
        }
        _ => bytes.truncate(at),
    }
    bytes
}

fn digit_runs(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = None;
    for (i, byte) in bytes.iter().enumerate() {
        match (byte.is_ascii_digit(), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                runs.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push((s, bytes.len()));
    }
    runs
}

/// `input` mutated one to four times.
pub fn mutate(input: &[u8], corpus: &[Vec<u8>], random: &mut Random) -> Vec<u8> {
    let mut bytes = input.to_vec();
    for _ in 0..1 + random.below(4) {
        bytes = mutate_once(&bytes, corpus, random);
    }
    bytes
}

/// What a reader did with one case.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    Parsed,
    Refused,
}

fn check_mesh(mesh: &MeshData) -> Result<(), String> {
    mesh.validate().map_err(|e| e.to_string())?;
    let finite = |rows: &[[f32; 3]]| rows.iter().flatten().all(|x| x.is_finite());
    if !finite(&mesh.vertices) {
        return Err("a non-finite vertex was returned".into());
    }
    if mesh.normals.as_deref().is_some_and(|n| !finite(n)) {
        return Err("a non-finite normal was returned".into());
    }
    if mesh.vertices.is_empty() {
        return Err("a mesh without vertices was returned".into());
    }
    Ok(())
}

/// Read `bytes` as a file called `name`; `Err` describes a failure.
pub fn check(bytes: &[u8], kind: Kind, name: &str) -> Result<Outcome, String> {
    let parsed = catch_unwind(AssertUnwindSafe(|| match kind {
        Kind::Obj => parse_obj(bytes, name),
        Kind::Ply => parse_ply(bytes, name),
    }));
    match parsed {
        Err(_) => Err("the reader panicked".into()),
        Ok(Ok(mesh)) => check_mesh(&mesh).map(|()| Outcome::Parsed),
        Ok(Err(error)) => {
            let message = error.to_string();
            if message.starts_with(name) {
                Ok(Outcome::Refused)
            } else {
                Err(format!("an error without the file's name: {message}"))
            }
        }
    }
}

/// The totals of a run and its failing cases (bytes and what went wrong).
#[derive(Debug, Default)]
pub struct Report {
    pub cases: usize,
    pub parsed: usize,
    pub refused: usize,
    pub failures: Vec<(Kind, Vec<u8>, String)>,
}

/// The seed files of a folder (`.obj` and `.ply`), in name order.
pub fn read_seeds(folder: &std::path::Path) -> std::io::Result<Vec<(Kind, Vec<u8>)>> {
    let mut paths: Vec<std::path::PathBuf> = std::fs::read_dir(folder)?
        .filter_map(|entry| Some(entry.ok()?.path()))
        .filter(|path| Kind::of(&path.to_string_lossy()).is_some())
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let kind = Kind::of(&path.to_string_lossy()).expect("filtered above");
            Ok((kind, std::fs::read(&path)?))
        })
        .collect()
}

/// `cases` mutated cases of the seed files, reproducible from `seed`.
pub fn run(seeds: &[(Kind, Vec<u8>)], cases: usize, seed: u64) -> Report {
    let mut random = Random::new(seed);
    let mut report = Report::default();
    if seeds.is_empty() {
        return report;
    }
    let partners = |kind: Kind| -> Vec<Vec<u8>> {
        seeds
            .iter()
            .filter(|(k, _)| *k == kind)
            .map(|(_, b)| b.clone())
            .collect()
    };
    let corpora = [partners(Kind::Obj), partners(Kind::Ply)];
    for _ in 0..cases {
        let (kind, input) = &seeds[random.below(seeds.len())];
        let corpus = &corpora[(*kind == Kind::Ply) as usize];
        let bytes = mutate(input, corpus, &mut random);
        report.cases += 1;
        match check(&bytes, *kind, "case") {
            Ok(Outcome::Parsed) => report.parsed += 1,
            Ok(Outcome::Refused) => report.refused += 1,
            Err(why) => report.failures.push((*kind, bytes, why)),
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> Vec<(Kind, Vec<u8>)> {
        let folder = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
        read_seeds(&folder).expect("the seed corpus")
    }

    #[test]
    fn every_seed_parses() {
        let seeds = seeds();
        assert!(seeds.len() >= 6);
        for (kind, bytes) in &seeds {
            assert_eq!(check(bytes, *kind, "seed"), Ok(Outcome::Parsed));
        }
    }

    #[test]
    fn a_short_run_finds_no_failure() {
        // `make fuzz` runs the same for millions of cases.
        let report = run(&seeds(), 200_000, 1);
        assert!(report.refused > 0 && report.parsed > 0, "{report:?}");
        let shown: Vec<String> = report
            .failures
            .iter()
            .take(3)
            .map(|(kind, bytes, why)| {
                format!("{kind:?} {why}: {:?}", String::from_utf8_lossy(bytes))
            })
            .collect();
        assert!(
            report.failures.is_empty(),
            "{} failures: {shown:#?}",
            report.failures.len()
        );
    }

    #[test]
    fn mutations_are_reproducible() {
        let seeds = seeds();
        let corpus: Vec<Vec<u8>> = seeds.iter().map(|(_, b)| b.clone()).collect();
        let one = mutate(&corpus[0], &corpus, &mut Random::new(5));
        let two = mutate(&corpus[0], &corpus, &mut Random::new(5));
        assert_eq!(one, two);
    }
}
