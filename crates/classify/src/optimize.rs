//! A small projected L-BFGS for box-constrained minimisation, used on the kernel
//! log-parameters (the negative log marginal likelihood is smooth and cheap to differentiate
//! relative to its evaluation, so a quasi-Newton method with bounds is the right tool).
//!
//! The direction is the two-loop L-BFGS product restricted to the variables that are not held
//! at a bound; the step is projected back into the box and accepted by Armijo backtracking.
//! A failed evaluation (e.g. Newton did not converge) counts as +∞ and shortens the step.

use crate::error::{Result, invalid};

/// Settings of [`minimize_box`].
#[derive(Clone, Debug)]
pub struct LbfgsOptions {
    /// Number of correction pairs kept.
    pub memory: usize,
    /// Largest number of iterations.
    pub max_iter: usize,
    /// Stop when the largest projected-gradient entry is at most this.
    pub pgtol: f64,
    /// Stop when the relative decrease of the objective is at most this.
    pub ftol: f64,
    /// Largest |Δx_i| of the first (steepest-descent) step; smaller when the start is
    /// known to be close to the minimiser.
    pub first_step: f64,
}

impl Default for LbfgsOptions {
    fn default() -> Self {
        Self {
            memory: 10,
            max_iter: 100,
            pgtol: 1e-5,
            ftol: 1e-10,
            first_step: 1.0,
        }
    }
}

/// Outcome of [`minimize_box`].
#[derive(Clone, Debug)]
pub struct Minimum {
    /// The minimiser found.
    pub x: Vec<f64>,
    /// Objective there.
    pub fx: f64,
    /// Gradient there.
    pub grad: Vec<f64>,
    /// Iterations taken.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Why it stopped.
    pub message: &'static str,
}

fn project(x: &mut [f64], lo: &[f64], hi: &[f64]) {
    for i in 0..x.len() {
        x[i] = x[i].clamp(lo[i], hi[i]);
    }
}

fn projected_gradient(x: &[f64], g: &[f64], lo: &[f64], hi: &[f64]) -> Vec<f64> {
    (0..x.len())
        .map(|i| {
            if (x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0) {
                0.0
            } else {
                g[i]
            }
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimise `f` (returning value and gradient) over the box [lo, hi] from `x0`.
pub fn minimize_box<F>(
    mut f: F,
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    opts: &LbfgsOptions,
) -> Result<Minimum>
where
    F: FnMut(&[f64]) -> Result<(f64, Vec<f64>)>,
{
    let n = x0.len();
    if lo.len() != n || hi.len() != n || (0..n).any(|i| lo[i] > hi[i]) {
        return Err(invalid("bounds do not match the starting point"));
    }
    let mut x = x0.to_vec();
    project(&mut x, lo, hi);
    let (mut fx, mut g) = f(&x)?;
    let mut evaluations = 1;
    let mut mem: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
    for iter in 0..opts.max_iter {
        let pg = projected_gradient(&x, &g, lo, hi);
        if pg.iter().fold(0.0f64, |m, v| m.max(v.abs())) <= opts.pgtol {
            return Ok(Minimum {
                x,
                fx,
                grad: g,
                iterations: iter,
                evaluations,
                message: "projected gradient below tolerance",
            });
        }
        let free: Vec<bool> = (0..n)
            .map(|i| pg[i] != 0.0 || (x[i] > lo[i] && x[i] < hi[i]))
            .collect();
        let masked =
            |v: &[f64]| -> Vec<f64> { (0..n).map(|i| if free[i] { v[i] } else { 0.0 }).collect() };
        // Two-loop recursion on the free variables.
        let mut q = masked(&g);
        let mut alphas = Vec::with_capacity(mem.len());
        for (s, y, rho) in mem.iter().rev() {
            let a = rho * dot(&masked(s), &q);
            for i in 0..n {
                q[i] -= a * if free[i] { y[i] } else { 0.0 };
            }
            alphas.push(a);
        }
        if let Some((s, y, _)) = mem.last() {
            let gamma = dot(s, y) / dot(y, y);
            q.iter_mut().for_each(|v| *v *= gamma);
        }
        for ((s, y, rho), a) in mem.iter().zip(alphas.into_iter().rev()) {
            let b = rho * dot(&masked(y), &q);
            for i in 0..n {
                q[i] += (a - b) * if free[i] { s[i] } else { 0.0 };
            }
        }
        let mut d: Vec<f64> = q.iter().map(|v| -v).collect();
        if dot(&d, &pg) >= 0.0 {
            mem.clear();
            d = pg.iter().map(|v| -v).collect();
        }
        let mut t = if mem.is_empty() {
            (opts.first_step / d.iter().fold(0.0f64, |m, v| m.max(v.abs()))).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..30 {
            let mut xn: Vec<f64> = (0..n).map(|i| x[i] + t * d[i]).collect();
            project(&mut xn, lo, hi);
            let step: Vec<f64> = (0..n).map(|i| xn[i] - x[i]).collect();
            if step.iter().all(|v| *v == 0.0) {
                break;
            }
            evaluations += 1;
            match f(&xn) {
                Ok((fnew, gnew)) if fnew.is_finite() && fnew <= fx + 1e-4 * dot(&g, &step) => {
                    accepted = Some((xn, fnew, gnew, step));
                    break;
                }
                Ok(_) => {}
                Err(e) => tracing::debug!("evaluation failed during line search: {e}"),
            }
            t *= 0.5;
        }
        let Some((xn, fnew, gnew, s)) = accepted else {
            return Ok(Minimum {
                x,
                fx,
                grad: g,
                iterations: iter,
                evaluations,
                message: "line search found no decrease",
            });
        };
        let y: Vec<f64> = (0..n).map(|i| gnew[i] - g[i]).collect();
        let sy = dot(&s, &y);
        if sy > 1e-10 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() {
            mem.push((s, y, 1.0 / sy));
            if mem.len() > opts.memory {
                mem.remove(0);
            }
        }
        let decrease = (fx - fnew) / fx.abs().max(fnew.abs()).max(1.0);
        x = xn;
        fx = fnew;
        g = gnew;
        if decrease <= opts.ftol {
            return Ok(Minimum {
                x,
                fx,
                grad: g,
                iterations: iter + 1,
                evaluations,
                message: "relative decrease below tolerance",
            });
        }
    }
    Ok(Minimum {
        x,
        fx,
        grad: g,
        iterations: opts.max_iter,
        evaluations,
        message: "iteration limit reached",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_rosenbrock_minimum_and_respects_bounds() {
        let rosen = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            Ok((
                (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2),
                vec![
                    -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                    200.0 * (b - a * a),
                ],
            ))
        };
        let opts = LbfgsOptions {
            max_iter: 500,
            pgtol: 1e-8,
            ftol: 0.0,
            ..Default::default()
        };
        let m = minimize_box(rosen, &[-1.2, 1.0], &[-5.0, -5.0], &[5.0, 5.0], &opts).unwrap();
        assert!(
            (m.x[0] - 1.0).abs() < 1e-5 && (m.x[1] - 1.0).abs() < 1e-5,
            "{:?}",
            m
        );
        // With the optimum outside the box the solution sits on the bound.
        let m = minimize_box(rosen, &[-1.2, 0.5], &[-5.0, -5.0], &[5.0, 0.5], &opts).unwrap();
        // KKT: on the upper bound of b with the gradient pushing outwards, stationary in a.
        assert_eq!(m.x[1], 0.5);
        assert!(m.grad[1] < 0.0 && m.grad[0].abs() < 1e-6, "{:?}", m);
        assert!((m.x[0] - 0.7086).abs() < 1e-3, "{:?}", m);
    }
}
