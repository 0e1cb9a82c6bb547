//! Undoing a mesh prediction of integer positions (dataset packs): each
//! vertex was stored as its value minus a prediction from vertices before
//! it, so decoding runs vertex by vertex in index order.

use crate::{Error, Result};

/// Rebuild the values `(n, 3)` whose residuals are `residuals` under
/// `rule` (one row per vertex): `[a, b, c]` predicts `a + b - c`,
/// `[a, -1, -1]` predicts `a`, `[-1, -1, -1]` the previous vertex (zero for
/// the first). Every index a rule names must come before its vertex.
pub fn parallelogram_undo(residuals: &[[i64; 3]], rule: &[[i64; 3]]) -> Result<Vec<[i64; 3]>> {
    if residuals.len() != rule.len() {
        return Err(Error::Invalid(format!(
            "residuals and rule: {} and {} rows",
            residuals.len(),
            rule.len()
        )));
    }
    let mut values: Vec<[i64; 3]> = Vec::with_capacity(residuals.len());
    for (v, (residual, &[a, b, c])) in residuals.iter().zip(rule).enumerate() {
        let earlier = |index: i64| -> Result<usize> {
            usize::try_from(index)
                .ok()
                .filter(|&i| i < v)
                .ok_or_else(|| Error::Invalid(format!("rule of vertex {v} names vertex {index}")))
        };
        let prediction = if c >= 0 {
            let (pa, pb, pc) = (
                values[earlier(a)?],
                values[earlier(b)?],
                values[earlier(c)?],
            );
            [0, 1, 2].map(|k| pa[k].wrapping_add(pb[k]).wrapping_sub(pc[k]))
        } else if a >= 0 {
            values[earlier(a)?]
        } else if v > 0 {
            values[v - 1]
        } else {
            [0; 3]
        };
        values.push([0, 1, 2].map(|k| residual[k].wrapping_add(prediction[k])));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undoes_each_kind_of_prediction() {
        let values = [[5, 6, 7], [9, 2, 4], [1, 1, 1], [8, 8, 8], [3, 0, -2]];
        let rule = [
            [-1, -1, -1],
            [0, -1, -1],
            [0, 1, -1],
            [1, 2, 0],
            [-1, -1, -1],
        ];
        let mut residuals = Vec::new();
        for (v, &[a, b, c]) in rule.iter().enumerate() {
            let p: [i64; 3] = if c >= 0 {
                [0, 1, 2]
                    .map(|k| values[a as usize][k] + values[b as usize][k] - values[c as usize][k])
            } else if a >= 0 {
                values[a as usize]
            } else if v > 0 {
                values[v - 1]
            } else {
                [0; 3]
            };
            residuals.push([0, 1, 2].map(|k| values[v][k] - p[k]));
        }
        assert_eq!(
            parallelogram_undo(&residuals, &rule).unwrap(),
            values.to_vec()
        );
    }

    #[test]
    fn refuses_a_rule_that_looks_ahead() {
        let residuals = [[0; 3]; 3];
        assert!(parallelogram_undo(&residuals, &[[-1; 3], [2, -1, -1], [-1; 3]]).is_err());
        assert!(parallelogram_undo(&residuals, &[[-1; 3], [0, 0, 7], [-1; 3]]).is_err());
        assert!(parallelogram_undo(&residuals[..2], &[[-1; 3]]).is_err());
    }
}
