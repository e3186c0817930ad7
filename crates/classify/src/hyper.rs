//! The layout of the GP's log-parameter vector θ, which the optimiser moves, model options fix
//! ([`crate::GpOptions`]'s `theta` and `start`) and [`crate::GpClassifier::hyper`] reports:
//! the log-amplitudes first — one shared `log α`, or one `log α_c` per class — then the
//! log-length-scales — one shared `log β`, or one `log β_k` per feature (ARD).
//!
//! [`HyperLayout`] is the only place that knows it: it builds θ (default start, isotropic start
//! expanded, values given by a user), splits it into the kernel and the class scales the
//! Laplace fit takes, joins them back, and lays out the gradient of log q the same way.

use crate::error::{Result, invalid};
use crate::kernel::RbfKernel;
use crate::laplace::unit_scales;
use faer::MatRef;

/// How θ is laid out for `classes` classes and `dim` features.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HyperLayout {
    classes: usize,
    dim: usize,
    ard: bool,
    class_amplitudes: bool,
}

impl HyperLayout {
    /// The layout with one length-scale per feature when `ard`, one amplitude per class when
    /// `class_amplitudes`.
    pub fn new(classes: usize, dim: usize, ard: bool, class_amplitudes: bool) -> Self {
        Self {
            classes,
            dim,
            ard,
            class_amplitudes,
        }
    }

    /// The layout of a given θ: ARD when it holds more than one length-scale. Refused when θ
    /// fits neither one nor `dim` length-scales, or when class amplitudes are asked of the
    /// binary model (which has one latent, so nothing to scale per class).
    pub fn of(theta: &[f64], classes: usize, dim: usize, class_amplitudes: bool) -> Result<Self> {
        if class_amplitudes && classes < 3 {
            return Err(invalid(
                "one amplitude per class needs the softmax model (3 or more classes)",
            ));
        }
        if class_amplitudes && theta.len() <= classes {
            return Err(invalid(format!(
                "{classes} class log-amplitudes and the length-scales needed, got {} log-parameters",
                theta.len()
            )));
        }
        let amplitudes = if class_amplitudes { classes } else { 1 };
        let betas = theta.len().saturating_sub(amplitudes);
        if betas != 1 && betas != dim {
            // Counted as the kernel's own parameters, `[log α, log β…]`.
            return Err(invalid(format!(
                "kernel needs 2 (isotropic) or {} (ARD) log-parameters, got {}",
                dim + 1,
                theta.len() + 1 - amplitudes
            )));
        }
        Ok(Self::new(classes, dim, betas > 1, class_amplitudes))
    }

    /// The same classes and features with one amplitude and one length-scale: the layout of the
    /// isotropic stage that ARD and class-amplitude fits start from.
    pub fn isotropic(&self) -> Self {
        Self::new(self.classes, self.dim, false, false)
    }

    /// Whether there is one length-scale per feature.
    pub fn is_ard(&self) -> bool {
        self.ard
    }

    /// Whether there is one amplitude per class.
    pub fn has_class_amplitudes(&self) -> bool {
        self.class_amplitudes
    }

    /// Number of leading log-amplitudes: one per class, or one.
    pub fn amplitudes(&self) -> usize {
        if self.class_amplitudes {
            self.classes
        } else {
            1
        }
    }

    /// Number of trailing log-length-scales: one per feature, or one.
    pub fn length_scales(&self) -> usize {
        if self.ard { self.dim } else { 1 }
    }

    /// Length of θ.
    pub fn len(&self) -> usize {
        self.amplitudes() + self.length_scales()
    }

    /// Always false: θ holds at least one amplitude and one length-scale.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// θ from one log-amplitude and one log-length-scale (an isotropic optimum
    /// `[log α, log β]`): α copied to every class, β to every feature, as the layout has them.
    pub fn expand(&self, iso: &[f64]) -> Vec<f64> {
        let mut theta = vec![iso[0]; self.amplitudes()];
        theta.extend(std::iter::repeat_n(iso[1], self.length_scales()));
        theta
    }

    /// The default start: α = 1 and β = median pairwise distance of (up to 200) rows of `x`.
    pub fn default_theta(&self, x: MatRef<'_, f64>) -> Vec<f64> {
        self.expand(&[0.0, median_distance(x).ln()])
    }

    /// θ from amplitudes and length-scales (not logs) as a user gives them: one length-scale
    /// is copied to every feature under ARD.
    pub fn from_values(&self, amplitudes: &[f64], length_scales: &[f64]) -> Vec<f64> {
        let mut theta: Vec<f64> = amplitudes.iter().map(|v| v.ln()).collect();
        if self.ard && length_scales.len() == 1 {
            theta.extend(std::iter::repeat_n(length_scales[0].ln(), self.dim));
        } else {
            theta.extend(length_scales.iter().map(|v| v.ln()));
        }
        theta
    }

    /// θ from one flat list of values as a user gives them (`gpsort train --hyper`): the
    /// amplitudes first ([`HyperLayout::amplitudes`] of them), then one length-scale, or one
    /// per feature under ARD; every value positive. Refused, saying what is needed, otherwise.
    pub fn from_given(&self, values: &[f64]) -> Result<Vec<f64>> {
        let amplitudes = self.amplitudes();
        let betas = values.len().saturating_sub(amplitudes);
        let fits = values.len() > amplitudes && (betas == 1 || (self.ard && betas == self.dim));
        if !fits || values.iter().any(|v| v.is_nan() || *v <= 0.0) {
            return Err(invalid(format!(
                "needs {amplitudes} positive amplitude(s), then one length-scale{}: got {} values {values:?}",
                if self.ard {
                    format!(" or {} (ARD)", self.dim)
                } else {
                    String::new()
                },
                values.len()
            )));
        }
        Ok(self.from_values(&values[..amplitudes], &values[amplitudes..]))
    }

    /// θ's log-amplitudes and log-length-scales.
    pub fn parts<'a>(&self, theta: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        theta.split_at(self.amplitudes().min(theta.len()))
    }

    /// θ with every log-amplitude shifted by `shift` (every amplitude scaled by e^shift).
    pub fn shift_amplitudes(&self, theta: &[f64], shift: f64) -> Vec<f64> {
        let mut t = theta.to_vec();
        for v in &mut t[..self.amplitudes()] {
            *v += shift;
        }
        t
    }

    /// θ for one more class, appended last: with class amplitudes its log-amplitude is the
    /// mean of the others'; the shared layout is unchanged.
    pub fn with_new_class(&self, theta: &[f64]) -> Vec<f64> {
        let mut t = theta.to_vec();
        if self.class_amplitudes {
            let c = self.classes;
            let mean = t[..c].iter().sum::<f64>() / c as f64;
            t.insert(c, mean);
        }
        t
    }

    /// θ as the kernel and class scales of the Laplace fit: `[log α, log β…]` with every scale 1,
    /// or with class amplitudes `[log α_1 … log α_C, log β…]` as a kernel of amplitude 1 and
    /// scales α_c².
    pub fn split(&self, theta: &[f64]) -> Result<(RbfKernel, Vec<f64>)> {
        if theta.len() != self.len() {
            return Err(invalid(format!(
                "{} log-parameters for a layout of {}",
                theta.len(),
                self.len()
            )));
        }
        if !self.class_amplitudes {
            let kernel = RbfKernel::from_theta(theta.to_vec(), self.dim)?;
            return Ok((kernel, unit_scales(self.classes)));
        }
        let (amplitudes, betas) = self.parts(theta);
        let kernel = RbfKernel::from_parts(0.0, betas, self.dim)?;
        if amplitudes.iter().any(|t| !t.is_finite()) {
            return Err(invalid("class log-amplitudes must be finite"));
        }
        let scale = amplitudes.iter().map(|t| (2.0 * t).exp()).collect();
        Ok((kernel, scale))
    }

    /// The inverse of [`HyperLayout::split`]: θ of a kernel and its class scales.
    pub fn join(&self, kernel: &RbfKernel, scale: &[f64]) -> Vec<f64> {
        if !self.class_amplitudes {
            return kernel.theta.clone();
        }
        let base = kernel.log_amplitude();
        let mut t: Vec<f64> = scale.iter().map(|s| 0.5 * s.ln() + base).collect();
        t.extend_from_slice(kernel.log_length_scales());
        t
    }

    /// The gradient of log q in this layout, from its gradients with respect to the kernel's own
    /// log-parameters and to each class's log-amplitude (with class amplitudes the kernel's own
    /// log α is fixed at 0, so its entry is left out).
    pub fn gradient(&self, kernel: Vec<f64>, class_log_amplitude: Vec<f64>) -> Vec<f64> {
        if !self.class_amplitudes {
            return kernel;
        }
        let mut g = class_log_amplitude;
        g.extend_from_slice(&kernel[1..]);
        g
    }
}

/// The optimiser's log-parameters as a kernel and class scales (see [`HyperLayout::split`]),
/// for a θ whose layout is known only by its length.
pub fn split_hyper(
    theta: &[f64],
    classes: usize,
    class_amplitudes: bool,
    dim: usize,
) -> Result<(RbfKernel, Vec<f64>)> {
    HyperLayout::of(theta, classes, dim, class_amplitudes)?.split(theta)
}

/// Median pairwise distance of (up to 200) rows of `x`; 1 when they all coincide.
fn median_distance(x: MatRef<'_, f64>) -> f64 {
    let n = x.nrows().min(200);
    let mut d = Vec::new();
    for i in 0..n {
        for j in 0..i {
            let s: f64 = (0..x.ncols())
                .map(|k| (x[(i, k)] - x[(j, k)]).powi(2))
                .sum();
            d.push(s.sqrt());
        }
    }
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2)
        .copied()
        .filter(|v| *v > 0.0)
        .unwrap_or(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn given_values_become_logs_in_the_layout_or_are_refused_saying_what_is_needed() {
        let iso = HyperLayout::new(3, 4, false, false);
        let t = iso.from_given(&[2.0, 0.5]).unwrap();
        assert_eq!(t, vec![2f64.ln(), 0.5f64.ln()]);
        // Under ARD one length-scale is copied to every feature, or one per feature is given.
        let ard = HyperLayout::new(3, 4, true, false);
        assert_eq!(ard.from_given(&[2.0, 0.5]).unwrap().len(), 5);
        assert_eq!(
            ard.from_given(&[2.0, 0.1, 0.2, 0.3, 0.4]).unwrap()[4],
            0.4f64.ln()
        );
        // One amplitude per class comes first.
        let per_class = HyperLayout::new(3, 4, false, true);
        assert_eq!(
            per_class.from_given(&[1.0, 2.0, 3.0, 0.5]).unwrap().len(),
            4
        );
        for bad in [&[2.0][..], &[2.0, 0.5, 0.5], &[2.0, -0.5], &[f64::NAN, 0.5]] {
            let e = iso.from_given(bad).unwrap_err().to_string();
            assert!(e.contains("1 positive amplitude(s)"), "{bad:?}: {e}");
        }
        assert!(
            ard.from_given(&[2.0, 0.5, 0.5])
                .unwrap_err()
                .to_string()
                .contains("or 4 (ARD)")
        );
        assert!(per_class.from_given(&[1.0, 0.5]).is_err());
    }

    #[test]
    fn split_and_join_are_inverse_in_every_layout() {
        let ard_amplitudes = HyperLayout::new(3, 2, true, true);
        let theta = vec![0.1, -0.2, 0.3, 0.5, 0.7];
        assert_eq!(HyperLayout::of(&theta, 3, 2, true).unwrap(), ard_amplitudes);
        let (kernel, scale) = ard_amplitudes.split(&theta).unwrap();
        let back = ard_amplitudes.join(&kernel, &scale);
        for (a, b) in back.iter().zip(&theta) {
            assert!((a - b).abs() < 1e-15);
        }
        let shared = HyperLayout::of(&[0.1, 0.4], 3, 2, false).unwrap();
        assert!(!shared.is_ard() && shared.len() == 2);
        assert_eq!(shared.expand(&[0.1, 0.4]), vec![0.1, 0.4]);
        assert_eq!(
            HyperLayout::new(3, 2, true, true).expand(&[0.1, 0.4]),
            vec![0.1, 0.1, 0.1, 0.4, 0.4]
        );
        assert!(HyperLayout::of(&[0.1, 0.2, 0.3, 0.4], 3, 2, false).is_err());
        assert!(HyperLayout::of(&[0.1, 0.2, 0.3], 2, 2, true).is_err());
    }
}
