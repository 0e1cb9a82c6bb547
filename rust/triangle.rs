//! Point–triangle closest point (Ericson, *Real-Time Collision Detection*,
//! §5.1.5), extended so degenerate triangles fall back to their edges instead
//! of dividing by a zero area.

use glam::Vec3A;

/// Which feature of the triangle the closest point lies on. Signed distance
/// needs it to pick the matching pseudo-normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    Face,
    /// Edge `i` joins corner `i` and corner `(i + 1) % 3`.
    Edge(u8),
    Vertex(u8),
}

#[derive(Clone, Copy, Debug)]
pub struct TriangleHit {
    pub point: Vec3A,
    /// Weights of corners a, b, c: `point = u a + v b + w c`, summing to one.
    pub barycentric: [f32; 3],
    pub feature: Feature,
}

/// The closest point to `p` on the segment from corner `i` (at `a`) to corner
/// `j` (at `b`), reported as an edge or a corner feature.
fn closest_on_segment(p: Vec3A, a: Vec3A, b: Vec3A, i: u8, j: u8) -> (Vec3A, f32, Feature) {
    let ab = b - a;
    let length_squared = ab.length_squared();
    let t = if length_squared > 0.0 {
        ((p - a).dot(ab) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let feature = if t <= 0.0 {
        Feature::Vertex(i)
    } else if t >= 1.0 {
        Feature::Vertex(j)
    } else {
        // Edge k joins corners k and k+1; (i, j) is one of (0,1), (1,2), (2,0).
        Feature::Edge(i)
    };
    (a + ab * t, t, feature)
}

/// Closest point on a triangle whose area vanished (collinear or repeated
/// corners): the best of its three edges.
fn closest_on_degenerate(p: Vec3A, corners: [Vec3A; 3]) -> TriangleHit {
    let mut best: Option<(f32, TriangleHit)> = None;
    for i in 0..3u8 {
        let j = (i + 1) % 3;
        let (point, t, feature) =
            closest_on_segment(p, corners[i as usize], corners[j as usize], i, j);
        let mut barycentric = [0.0f32; 3];
        barycentric[i as usize] = 1.0 - t;
        barycentric[j as usize] += t;
        let distance = (p - point).length_squared();
        if best.as_ref().is_none_or(|(d, _)| distance < *d) {
            best = Some((
                distance,
                TriangleHit {
                    point,
                    barycentric,
                    feature,
                },
            ));
        }
    }
    best.expect("three edges were tried").1
}

/// Closest point to `p` on triangle `(a, b, c)`.
#[inline]
pub fn closest_point(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> TriangleHit {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return corner(a, 0);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return corner(b, 1);
    }
    // The region tests multiply two dot products, i.e. fourth powers of the
    // mesh's lengths: in float32 they underflow for triangles under ~1e-9
    // and overflow past ~1e9 (distances off by up to 181x at scales 1e-10
    // and 1e12). In float64 they hold for every coordinate the kernels
    // accept, at the cost of a few scalar multiplies per candidate.
    let [d1, d2, d3, d4] = [d1, d2, d3, d4].map(f64::from);
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let denominator = d1 - d3;
        if denominator > 0.0 {
            let v = (d1 / denominator) as f32;
            return edge(a + ab * v, [1.0 - v, v, 0.0], 0);
        }
    }
    let cp = p - c;
    let d5 = f64::from(ab.dot(cp));
    let d6 = f64::from(ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return corner(c, 2);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let denominator = d2 - d6;
        if denominator > 0.0 {
            let w = (d2 / denominator) as f32;
            return edge(a + ac * w, [1.0 - w, 0.0, w], 2);
        }
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let denominator = (d4 - d3) + (d5 - d6);
        if denominator > 0.0 {
            let w = ((d4 - d3) / denominator) as f32;
            return edge(b + (c - b) * w, [0.0, 1.0 - w, w], 1);
        }
    }
    let sum = va + vb + vc;
    // `sum` is |ab × ac|², computed as a difference of products whose rounding
    // error is ~1e-7 of |ab|²|ac|². Below 1e-6 of that (corner angles under
    // ~0.06°) the interior formula is noise, so use the edges instead: the
    // answer is then off by at most the sliver's height.
    let solid = sum > 1e-6 * f64::from(ab.length_squared()) * f64::from(ac.length_squared());
    if !solid {
        return closest_on_degenerate(p, [a, b, c]);
    }
    let inverse = 1.0 / sum;
    let v = (vb * inverse) as f32;
    let w = (vc * inverse) as f32;
    TriangleHit {
        point: a + ab * v + ac * w,
        barycentric: [1.0 - v - w, v, w],
        feature: Feature::Face,
    }
}

#[inline]
fn corner(point: Vec3A, index: u8) -> TriangleHit {
    let mut barycentric = [0.0; 3];
    barycentric[index as usize] = 1.0;
    TriangleHit {
        point,
        barycentric,
        feature: Feature::Vertex(index),
    }
}

#[inline]
fn edge(point: Vec3A, barycentric: [f32; 3], index: u8) -> TriangleHit {
    TriangleHit {
        point,
        barycentric,
        feature: Feature::Edge(index),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3a;

    fn brute_force(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> f32 {
        let mut best = f32::INFINITY;
        let n = 400;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let u = i as f32 / n as f32;
                let v = j as f32 / n as f32;
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min((p - q).length());
            }
        }
        best
    }

    #[test]
    fn matches_dense_sampling_in_every_region() {
        let (a, b, c) = (
            vec3a(0.0, 0.0, 0.0),
            vec3a(1.0, 0.0, 0.0),
            vec3a(0.2, 0.9, 0.1),
        );
        for p in [
            vec3a(0.3, 0.3, 0.5),
            vec3a(-1.0, -1.0, 0.0),
            vec3a(2.0, -0.1, 0.3),
            vec3a(0.5, -1.0, 0.0),
            vec3a(0.2, 2.0, 0.0),
            vec3a(1.0, 1.0, -0.2),
            vec3a(-0.5, 0.5, 0.0),
        ] {
            let hit = closest_point(p, a, b, c);
            let reference = brute_force(p, a, b, c);
            assert!(((p - hit.point).length() - reference).abs() < 4e-3);
            let rebuilt = a * hit.barycentric[0] + b * hit.barycentric[1] + c * hit.barycentric[2];
            assert!((rebuilt - hit.point).length() < 1e-5);
        }
    }

    #[test]
    fn degenerate_triangles_give_finite_answers() {
        let p = vec3a(0.3, 0.7, -0.2);
        for (a, b, c) in [
            (Vec3A::ZERO, Vec3A::ZERO, Vec3A::ZERO),
            (Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0),
            (Vec3A::ZERO, Vec3A::X, Vec3A::X),
        ] {
            let hit = closest_point(p, a, b, c);
            assert!(hit.point.is_finite());
            assert!(hit.barycentric.iter().all(|w| w.is_finite()));
            let sum: f32 = hit.barycentric.iter().sum();
            assert!((sum - 1.0).abs() < 1e-6);
        }
        let hit = closest_point(p, Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0);
        assert!((hit.point - vec3a(0.3, 0.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn answers_scale_with_the_mesh_from_1e_minus_10_to_1e12() {
        let (a, b, c) = (
            vec3a(0.0, 0.0, 0.0),
            vec3a(1.0, 0.0, 0.0),
            vec3a(0.2, 0.9, 0.1),
        );
        let probes = [
            vec3a(0.3, 0.3, 0.5),
            vec3a(2.0, -0.1, 0.3),
            vec3a(1.0, 1.0, -0.2),
        ];
        for scale in [1e-10f32, 1e-5, 1e6, 1e12] {
            for p in probes {
                let unit = (p - closest_point(p, a, b, c).point).length();
                let hit = closest_point(p * scale, a * scale, b * scale, c * scale);
                let scaled = (p * scale - hit.point).length() / scale;
                assert!(
                    (scaled - unit).abs() < 1e-4 * unit.max(1.0),
                    "scale {scale}: {scaled} against {unit}"
                );
            }
        }
    }
}
