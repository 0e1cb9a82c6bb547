//! Gather-sum, the core of ParserNet's `G = W M` (paper eq. 6) with a sparse
//! `W` stored as `K` weights per output row:
//!
//! `out[b, i] = Σ_k weights[b, i, k] · sources[b, indices[i, k]]`
//!
//! and its backward. Both stream `weights` once; the forward is bound by
//! loads (a weight and a source row per term), the backward by its scatter.

mod fma;

use std::ops::{Add, AddAssign, Mul};

use rayon::prelude::*;

use crate::error::{Error, Result};

/// The float types the kernels run in: f32 for speed, f64 so gradient checks
/// can test the very same code at double precision.
pub trait Real:
    Copy + Default + Send + Sync + Add<Output = Self> + Mul<Output = Self> + AddAssign
{
    /// A source row padded to four lanes, so one term of the portable
    /// forward is one vector multiply and one add.
    type Quad: Copy + Send + Sync + Add<Output = Self::Quad> + Mul<Output = Self::Quad>;
    fn quad(row: &[Self; 3]) -> Self::Quad;
    fn splat(value: Self) -> Self::Quad;
    fn xyz(quad: Self::Quad) -> [Self; 3];

    /// Run the forward pass on a CPU-specific path if there is one for this
    /// type here; false leaves it to the portable loop.
    fn try_fast_forward(
        _shape: GatherShape,
        _weights: &[Self],
        _indices: &[i32],
        _sources: &[[Self; 3]],
        _out: &mut [[Self; 3]],
    ) -> bool {
        false
    }
}

impl Real for f32 {
    type Quad = glam::Vec4;
    fn quad(row: &[f32; 3]) -> glam::Vec4 {
        glam::Vec4::new(row[0], row[1], row[2], 0.0)
    }
    fn splat(value: f32) -> glam::Vec4 {
        glam::Vec4::splat(value)
    }
    fn xyz(quad: glam::Vec4) -> [f32; 3] {
        quad.truncate().to_array()
    }

    fn try_fast_forward(
        shape: GatherShape,
        weights: &[f32],
        indices: &[i32],
        sources: &[[f32; 3]],
        out: &mut [[f32; 3]],
    ) -> bool {
        fma::forward(shape, weights, indices, sources, out)
    }
}

impl Real for f64 {
    type Quad = glam::DVec4;
    fn quad(row: &[f64; 3]) -> glam::DVec4 {
        glam::DVec4::new(row[0], row[1], row[2], 0.0)
    }
    fn splat(value: f64) -> glam::DVec4 {
        glam::DVec4::splat(value)
    }
    fn xyz(quad: glam::DVec4) -> [f64; 3] {
        quad.truncate().to_array()
    }
}

/// Output rows per rayon task.
const ROW_CHUNK: usize = 256;
/// Row blocks a mesh's scatter is split into when the batch is too small to
/// keep the cores busy. Fixed, so the result never depends on thread count.
const SCATTER_BLOCKS: usize = 16;
/// From this batch size up, each mesh's scatter runs whole on one task.
const SCATTER_BATCH_PARALLEL: usize = 4;

/// Shapes of one gather-sum: `batch` meshes, `rows` outputs (m) with `k`
/// terms each, gathering from `sources` (n) rows per mesh.
#[derive(Clone, Copy, Debug)]
pub struct GatherShape {
    pub batch: usize,
    pub rows: usize,
    pub k: usize,
    pub sources: usize,
}

impl GatherShape {
    /// Check every buffer length and that each index is a valid source row.
    pub fn check(&self, weights: usize, indices: &[i32], sources: usize) -> Result<()> {
        let GatherShape {
            batch,
            rows,
            k,
            sources: n,
        } = *self;
        if weights != batch * rows * k {
            return Err(Error::invalid(format!(
                "weights: expected {batch}x{rows}x{k} values, got {weights}"
            )));
        }
        if indices.len() != rows * k {
            return Err(Error::invalid(format!(
                "indices: expected {rows}x{k} values, got {}",
                indices.len()
            )));
        }
        if sources != batch * n {
            return Err(Error::invalid(format!(
                "sources: expected {batch}x{n} rows, got {sources}"
            )));
        }
        if let Some(p) = indices.iter().position(|&i| i < 0 || i as usize >= n) {
            return Err(Error::invalid(format!(
                "indices[{}, {}] = {} is not a row of sources (0 <= index < {n})",
                p / k.max(1),
                p % k.max(1),
                indices[p]
            )));
        }
        Ok(())
    }
}

/// Forward pass; `out` has `batch * rows` rows.
pub fn gather_sum<T: Real>(
    shape: GatherShape,
    weights: &[T],
    indices: &[i32],
    sources: &[[T; 3]],
    out: &mut [[T; 3]],
) -> Result<()> {
    shape.check(weights.len(), indices, sources.len())?;
    let GatherShape { batch, rows, k, .. } = shape;
    if batch == 0 || rows == 0 || k == 0 {
        out.iter_mut().for_each(|row| *row = [T::default(); 3]);
        return Ok(());
    }
    if T::try_fast_forward(shape, weights, indices, sources, out) {
        return Ok(());
    }
    // Source rows padded to four lanes make each term one vector multiply
    // and add.
    let padded: Vec<T::Quad> = sources.par_iter().map(T::quad).collect();
    let target = SharedRows(out.as_mut_ptr());
    for_each_task(shape, |first_mesh, meshes, row_range| {
        let job = GroupJob {
            shape,
            first_mesh,
            weights,
            indices,
            padded: &padded,
        };
        with_group_size!(meshes, G => job.run::<G>(row_range, &target))
    });
    Ok(())
}

/// Split a forward pass into tasks of up to `GROUP` meshes (which share
/// each loaded index, and whose accumulators are independent chains) by
/// `ROW_CHUNK` output rows, and run them in parallel:
/// `task(first_mesh, mesh_count, rows)`.
fn for_each_task(shape: GatherShape, task: impl Fn(usize, usize, std::ops::Range<usize>) + Sync) {
    let groups = shape.batch.div_ceil(GROUP);
    let blocks = shape.rows.div_ceil(ROW_CHUNK);
    (0..groups * blocks).into_par_iter().for_each(|index| {
        let (group, block) = (index / blocks, index % blocks);
        let first_mesh = group * GROUP;
        let meshes = (shape.batch - first_mesh).min(GROUP);
        task(
            first_mesh,
            meshes,
            block * ROW_CHUNK..((block + 1) * ROW_CHUNK).min(shape.rows),
        );
    });
}

/// Meshes per forward task (measured: 1 → 10.4 ms, 2 → 9.2, 4 → 8.2,
/// 8 → 10.2 for B = 64, m = 7,000, K = 50 on two cores).
const GROUP: usize = 4;

/// Evaluate `$body` with the const `$g` bound to the run-time group size
/// `$meshes` (1 ..= GROUP), so each size gets its own unrolled loop.
macro_rules! with_group_size {
    ($meshes:expr, $g:ident => $body:expr) => {
        match $meshes {
            4 => {
                const $g: usize = 4;
                $body
            }
            3 => {
                const $g: usize = 3;
                $body
            }
            2 => {
                const $g: usize = 2;
                $body
            }
            _ => {
                const $g: usize = 1;
                $body
            }
        }
    };
}
use with_group_size;

/// The output buffer, written from several tasks at disjoint rows.
struct SharedRows<T>(*mut [T; 3]);
// SAFETY: every (mesh, row) output is written by exactly one task (tasks
// partition meshes into groups and rows into blocks), and the buffer outlives
// the parallel loop that uses it.
unsafe impl<T: Send> Sync for SharedRows<T> {}

struct GroupJob<'a, T: Real> {
    shape: GatherShape,
    first_mesh: usize,
    weights: &'a [T],
    indices: &'a [i32],
    padded: &'a [T::Quad],
}

impl<T: Real> GroupJob<'_, T> {
    /// Output rows `row_range` of meshes `first_mesh .. first_mesh + G`.
    #[inline(always)]
    fn run<const G: usize>(&self, row_range: std::ops::Range<usize>, out: &SharedRows<T>) {
        let GatherShape {
            rows,
            k,
            sources: n,
            ..
        } = self.shape;
        let meshes: [&[T::Quad]; G] = std::array::from_fn(|g| {
            let b = self.first_mesh + g;
            &self.padded[b * n..(b + 1) * n]
        });
        for i in row_range {
            let row_indices = &self.indices[i * k..(i + 1) * k];
            let row_weights: [&[T]; G] = std::array::from_fn(|g| {
                let start = ((self.first_mesh + g) * rows + i) * k;
                &self.weights[start..start + k]
            });
            let mut acc = [T::splat(T::default()); G];
            for (term, &j) in row_indices.iter().enumerate() {
                for g in 0..G {
                    // SAFETY: `check` proved 0 <= j < n, and term < k.
                    let (s, w) = unsafe {
                        (
                            *meshes[g].get_unchecked(j as usize),
                            *row_weights[g].get_unchecked(term),
                        )
                    };
                    acc[g] = acc[g] + T::splat(w) * s;
                }
            }
            for (g, value) in acc.into_iter().enumerate() {
                // SAFETY: see `SharedRows`; the index is below batch * rows.
                unsafe { *out.0.add((self.first_mesh + g) * rows + i) = T::xyz(value) };
            }
        }
    }
}

/// Backward pass: from `grad_out` (`batch * rows` rows) compute
/// `grad_weights[b,i,k] = grad_out[b,i] · sources[b, indices[i,k]]` and
/// `grad_sources[b,j] = Σ_{i,k : indices[i,k] = j} weights[b,i,k] grad_out[b,i]`.
pub fn gather_sum_backward<T: Real>(
    shape: GatherShape,
    weights: &[T],
    indices: &[i32],
    sources: &[[T; 3]],
    grad_out: &[[T; 3]],
    grad_weights: &mut [T],
    grad_sources: &mut [[T; 3]],
) -> Result<()> {
    shape.check(weights.len(), indices, sources.len())?;
    let GatherShape {
        batch,
        rows,
        k,
        sources: n,
    } = shape;
    if grad_out.len() != batch * rows {
        return Err(Error::invalid(format!(
            "grad_out: expected {batch}x{rows} rows, got {}",
            grad_out.len()
        )));
    }
    grad_sources
        .iter_mut()
        .for_each(|row| *row = [T::default(); 3]);
    if rows == 0 || k == 0 {
        return Ok(());
    }
    grad_weights
        .par_chunks_mut(ROW_CHUNK * k)
        .enumerate()
        .for_each(|(chunk, out)| {
            let first = chunk * ROW_CHUNK;
            for (offset, row_out) in out.chunks_mut(k).enumerate() {
                let global = first + offset;
                let (b, i) = (global / rows, global % rows);
                let g = grad_out[global];
                let mesh = &sources[b * n..(b + 1) * n];
                for (value, &j) in row_out.iter_mut().zip(&indices[i * k..(i + 1) * k]) {
                    // SAFETY: `check` proved 0 <= j < n.
                    let s = unsafe { mesh.get_unchecked(j as usize) };
                    *value = g[0] * s[0] + g[1] * s[1] + g[2] * s[2];
                }
            }
        });

    let scatter_rows = |out: &mut [[T; 3]], b: usize, range: std::ops::Range<usize>| {
        for i in range {
            let g = grad_out[b * rows + i];
            let row_weights = &weights[(b * rows + i) * k..(b * rows + i + 1) * k];
            for (&w, &j) in row_weights.iter().zip(&indices[i * k..(i + 1) * k]) {
                // SAFETY: `check` proved 0 <= j < n == out.len().
                let target = unsafe { out.get_unchecked_mut(j as usize) };
                target[0] += w * g[0];
                target[1] += w * g[1];
                target[2] += w * g[2];
            }
        }
    };
    if batch >= SCATTER_BATCH_PARALLEL {
        grad_sources
            .par_chunks_mut(n.max(1))
            .enumerate()
            .for_each(|(b, out)| scatter_rows(out, b, 0..rows));
    } else {
        // Few meshes: scatter fixed row blocks into private buffers in
        // parallel, then add the buffers in block order (deterministic).
        let block = rows.div_ceil(SCATTER_BLOCKS);
        for (b, out) in grad_sources.chunks_mut(n.max(1)).enumerate() {
            let partials: Vec<Vec<[T; 3]>> = (0..SCATTER_BLOCKS)
                .into_par_iter()
                .map(|blk| {
                    let mut partial = vec![[T::default(); 3]; n];
                    let start = (blk * block).min(rows);
                    scatter_rows(&mut partial, b, start..(start + block).min(rows));
                    partial
                })
                .collect();
            for partial in partials {
                for (target, value) in out.iter_mut().zip(partial) {
                    target[0] += value[0];
                    target[1] += value[1];
                    target[2] += value[2];
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(shape: GatherShape, w: &[f32], idx: &[i32], src: &[[f32; 3]]) -> Vec<[f32; 3]> {
        let mut out = vec![[0.0f32; 3]; shape.batch * shape.rows];
        for b in 0..shape.batch {
            for i in 0..shape.rows {
                for kk in 0..shape.k {
                    let j = idx[i * shape.k + kk] as usize;
                    let weight = w[(b * shape.rows + i) * shape.k + kk];
                    for c in 0..3 {
                        out[b * shape.rows + i][c] += weight * src[b * shape.sources + j][c];
                    }
                }
            }
        }
        out
    }

    #[test]
    fn forward_matches_naive_loop() {
        let shape = GatherShape {
            batch: 3,
            rows: 700,
            k: 5,
            sources: 40,
        };
        let w: Vec<f32> = (0..3 * 700 * 5)
            .map(|x| ((x * 7) % 11) as f32 / 11.0)
            .collect();
        let idx: Vec<i32> = (0..700 * 5).map(|x| (x * 13) % 40).collect();
        let src: Vec<[f32; 3]> = (0..120).map(|x| [x as f32, -(x as f32), 0.5]).collect();
        let mut out = vec![[0.0; 3]; 3 * 700];
        gather_sum(shape, &w, &idx, &src, &mut out).unwrap();
        for (got, want) in out.iter().zip(naive(shape, &w, &idx, &src)) {
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-3 * want[c].abs().max(1.0));
            }
        }
    }

    #[test]
    fn rejects_index_past_sources() {
        let shape = GatherShape {
            batch: 1,
            rows: 1,
            k: 2,
            sources: 2,
        };
        let mut out = vec![[0.0; 3]; 1];
        let error = gather_sum(shape, &[1.0, 1.0], &[0, 2], &[[0.0; 3]; 2], &mut out).unwrap_err();
        assert!(error.to_string().contains("indices[0, 1]"));
    }
}
