//! The f32 forward pass with fused multiply-adds (x86-64 CPUs with FMA,
//! detected at run time), reading source rows in place.
//!
//! Each term is one FMA of a broadcast weight and a source row loaded as four
//! lanes straight from the `(n, 3)` buffer: the fourth lane is the next row's
//! x, which lands in an accumulator lane that is thrown away. Only the very
//! last row of the buffer has no next row, so the last mesh is read from a
//! copy with one float of slack. Skipping a padded copy of every mesh saves
//! the memory traffic and page faults that cost as much as the sum itself.

// Elsewhere than x86-64 `forward` only says no; the rest goes unused.
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code, unused_imports))]

use super::{GatherShape, SharedRows, for_each_task, with_group_size};
use crate::mesh;

/// Runs the forward pass and returns true, or returns false when this CPU
/// has no FMA (the caller then runs the portable loop).
pub(super) fn forward(
    shape: GatherShape,
    weights: &[f32],
    indices: &[i32],
    sources: &[[f32; 3]],
    out: &mut [[f32; 3]],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") {
        let n = shape.sources;
        let flat = mesh::flatten(sources);
        let mut last_mesh = flat[(shape.batch - 1) * n * 3..].to_vec();
        last_mesh.push(0.0);
        let target = SharedRows(out.as_mut_ptr());
        for_each_task(shape, |first_mesh, meshes, row_range| {
            // The rows of mesh b: every load of 4 floats at 3 j stays in bounds.
            let mesh_rows = |b: usize| -> &[f32] {
                if b + 1 == shape.batch {
                    &last_mesh
                } else {
                    &flat[b * n * 3..]
                }
            };
            let job = Job {
                shape,
                first_mesh,
                weights,
                indices,
            };
            // SAFETY: the CPU has FMA (checked above); `mesh_rows` leaves at
            // least one float after every row; indices were range-checked.
            unsafe {
                with_group_size!(meshes, G => job.run::<G>(
                    row_range,
                    std::array::from_fn(|g| mesh_rows(first_mesh + g)),
                    &target,
                ))
            }
        });
        return true;
    }
    false
}

struct Job<'a> {
    shape: GatherShape,
    first_mesh: usize,
    weights: &'a [f32],
    indices: &'a [i32],
}

impl Job<'_> {
    /// Output rows `row_range` of meshes `first_mesh .. first_mesh + G`,
    /// whose sources are `meshes` (row j at floats `3 j .. 3 j + 3`, with at
    /// least one readable float after the last row).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,fma")]
    unsafe fn run<const G: usize>(
        &self,
        row_range: std::ops::Range<usize>,
        meshes: [&[f32]; G],
        out: &SharedRows<f32>,
    ) {
        use std::arch::x86_64::{
            __m128, _mm_fmadd_ps, _mm_loadu_ps, _mm_set1_ps, _mm_setzero_ps, _mm_shuffle_ps,
            _mm_storeu_ps,
        };
        let GatherShape { rows, k, .. } = self.shape;
        for i in row_range {
            let row_indices = &self.indices[i * k..(i + 1) * k];
            let row_weights: [&[f32]; G] = std::array::from_fn(|g| {
                let start = ((self.first_mesh + g) * rows + i) * k;
                &self.weights[start..start + k]
            });
            let mut acc: [__m128; G] = [_mm_setzero_ps(); G];
            // Four terms at a time: one load brings four weights and shuffles
            // broadcast them, so a term costs ~1.3 loads instead of 2.
            let blocks = k / 4;
            for block in 0..blocks {
                let j = &row_indices[4 * block..4 * block + 4];
                for g in 0..G {
                    // SAFETY: 4 * block + 4 <= k, the row's length; every
                    // index is below n and row n - 1 has a float after it.
                    unsafe {
                        let w = _mm_loadu_ps(row_weights[g].as_ptr().add(4 * block));
                        let s = |lane: usize| {
                            _mm_loadu_ps(meshes[g].as_ptr().add(3 * j[lane] as usize))
                        };
                        acc[g] = _mm_fmadd_ps(_mm_shuffle_ps::<0x00>(w, w), s(0), acc[g]);
                        acc[g] = _mm_fmadd_ps(_mm_shuffle_ps::<0x55>(w, w), s(1), acc[g]);
                        acc[g] = _mm_fmadd_ps(_mm_shuffle_ps::<0xAA>(w, w), s(2), acc[g]);
                        acc[g] = _mm_fmadd_ps(_mm_shuffle_ps::<0xFF>(w, w), s(3), acc[g]);
                    }
                }
            }
            for (term, &j) in row_indices.iter().enumerate().skip(4 * blocks) {
                for g in 0..G {
                    // SAFETY: as above, term < k.
                    unsafe {
                        let s = _mm_loadu_ps(meshes[g].as_ptr().add(3 * j as usize));
                        let w = _mm_set1_ps(*row_weights[g].get_unchecked(term));
                        acc[g] = _mm_fmadd_ps(w, s, acc[g]);
                    }
                }
            }
            for (g, value) in acc.into_iter().enumerate() {
                let mut lanes = [0.0f32; 4];
                // SAFETY: `lanes` holds four floats; for `out`, see
                // `SharedRows` (each row is written by one task only).
                unsafe {
                    _mm_storeu_ps(lanes.as_mut_ptr(), value);
                    *out.0.add((self.first_mesh + g) * rows + i) = [lanes[0], lanes[1], lanes[2]];
                }
            }
        }
    }
}
