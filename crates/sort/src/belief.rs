//! A class belief: a probability vector with the uncertainty measures the policies decide on.

use serde::Serialize;

/// Probabilities below this are clamped when taking logs, so that one confident wrong view
/// cannot veto a class forever when views are fused.
const LOG_FLOOR: f64 = 1e-6;

/// What an object is called when [`Belief::called`] names no class.
pub const UNKNOWN: &str = "unknown";

/// What the classifier believes about one object view (or, fused, about one object).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Belief {
    /// Class probabilities, summing to 1.
    pub proba: Vec<f64>,
    /// Latent (pre-softmax) predictive variance when the classifier has one (a GP does);
    /// large means "I have not seen anything like this".
    pub latent_var: Option<f64>,
    /// How many views were fused into this belief.
    pub views: usize,
    /// How unlike the training views this is, as a multiple of the model's calibrated
    /// threshold: above 1 the object is like none of the trained classes ("unknown"). `None`
    /// when the model has no novelty calibration.
    pub novelty: Option<f64>,
}

impl Belief {
    /// A single-view belief. Non-finite or negative entries are treated as 0 and the vector is
    /// renormalised; an all-zero vector becomes uniform.
    pub fn new(proba: Vec<f64>, latent_var: Option<f64>) -> Self {
        Belief {
            proba: normalised(proba),
            latent_var,
            views: 1,
            novelty: None,
        }
    }

    /// The same belief with a novelty figure (see [`Belief::novelty`]).
    pub fn with_novelty(mut self, novelty: Option<f64>) -> Self {
        self.novelty = novelty;
        self
    }

    /// Whether the object is like none of the trained classes (novelty above 1).
    pub fn is_unknown(&self) -> bool {
        self.novelty.is_some_and(|n| n > 1.0)
    }

    /// The class the object is called: the most probable one, or `None` when it is like none
    /// of the trained classes ([`Belief::is_unknown`]) or there is no evidence at all (a
    /// fragment, a view too thin to describe: no view fused).
    pub fn called(&self) -> Option<usize> {
        (self.views > 0 && !self.is_unknown()).then(|| self.best().0)
    }

    /// The name the object is called by: its class among `classes` (in the order of the
    /// probabilities), or [`UNKNOWN`].
    pub fn called_name<'a>(&self, classes: &'a [String]) -> &'a str {
        self.called()
            .and_then(|c| classes.get(c))
            .map_or(UNKNOWN, String::as_str)
    }

    /// The uniform belief over `n` classes (no evidence).
    pub fn uniform(n: usize) -> Self {
        Belief {
            proba: vec![1.0 / n as f64; n],
            latent_var: None,
            views: 0,
            novelty: None,
        }
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.proba.len()
    }

    /// The most probable class and its probability (ties: the lowest index).
    pub fn best(&self) -> (usize, f64) {
        self.proba
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |b, (i, p)| if p > b.1 { (i, p) } else { b },
            )
    }

    /// Shannon entropy in nats.
    pub fn entropy(&self) -> f64 {
        entropy(&self.proba)
    }

    /// Gap between the two most probable classes.
    pub fn margin(&self) -> f64 {
        let mut p = self.proba.clone();
        p.sort_by(|a, b| b.total_cmp(a));
        p[0] - p.get(1).copied().unwrap_or(0.0)
    }

    /// Combine two beliefs about the same object from independent views: with a uniform class
    /// prior, p(c | v₁, v₂) ∝ p(c | v₁) · p(c | v₂). Latent variances combine as precisions.
    pub fn fuse(&self, other: &Belief) -> Belief {
        assert_eq!(
            self.classes(),
            other.classes(),
            "beliefs over different classes"
        );
        let log: Vec<f64> = self
            .proba
            .iter()
            .zip(&other.proba)
            .map(|(a, b)| a.max(LOG_FLOOR).ln() + b.max(LOG_FLOOR).ln())
            .collect();
        let latent_var = match (self.latent_var, other.latent_var) {
            (Some(a), Some(b)) if a > 0.0 && b > 0.0 => Some(1.0 / (1.0 / a + 1.0 / b)),
            (a, b) => a.or(b),
        };
        // Each view measures, with noise, how unlike the training views the object is: the
        // fused novelty is their mean. The smaller of the two would let an object of no class
        // pass as familiar as soon as one of several looks fell near a training code (with 80%
        // of single views caught, three looks would catch half).
        let novelty = match (self.novelty, other.novelty) {
            (Some(a), Some(b)) => {
                let (wa, wb) = (self.views.max(1) as f64, other.views.max(1) as f64);
                Some((a * wa + b * wb) / (wa + wb))
            }
            (a, b) => a.or(b),
        };
        Belief {
            proba: softmax(&log),
            latent_var,
            views: self.views + other.views,
            novelty,
        }
    }
}

/// Shannon entropy (nats) of a probability vector.
pub fn entropy(p: &[f64]) -> f64 {
    -p.iter()
        .filter(|&&x| x > 0.0)
        .map(|x| x * x.ln())
        .sum::<f64>()
}

fn softmax(log: &[f64]) -> Vec<f64> {
    let m = log.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    normalised(log.iter().map(|l| (l - m).exp()).collect())
}

fn normalised(mut p: Vec<f64>) -> Vec<f64> {
    for x in &mut p {
        if !x.is_finite() || *x < 0.0 {
            *x = 0.0;
        }
    }
    let s: f64 = p.iter().sum();
    if s > 0.0 {
        p.iter_mut().for_each(|x| *x /= s);
    } else {
        let n = p.len() as f64;
        p.iter_mut().for_each(|x| *x = 1.0 / n);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_object_is_called_its_best_class_unless_unknown_or_without_evidence() {
        let b = Belief::new(vec![0.2, 0.7, 0.1], None);
        assert_eq!(b.called(), Some(1));
        assert_eq!(b.clone().with_novelty(Some(0.9)).called(), Some(1));
        assert_eq!(b.with_novelty(Some(1.2)).called(), None);
        assert_eq!(Belief::uniform(3).called(), None);
        let names = ["a".to_string(), "b".to_string()];
        assert_eq!(Belief::new(vec![0.2, 0.8], None).called_name(&names), "b");
        assert_eq!(
            Belief::new(vec![0.2, 0.8], None)
                .with_novelty(Some(1.5))
                .called_name(&names),
            UNKNOWN
        );
    }

    #[test]
    fn fused_novelty_is_the_mean_over_views() {
        let one = Belief::new(vec![0.6, 0.4], None).with_novelty(Some(1.6));
        let two = Belief::new(vec![0.6, 0.4], None)
            .with_novelty(Some(0.7))
            .fuse(&Belief::new(vec![0.6, 0.4], None).with_novelty(Some(0.7)));
        assert_eq!(two.novelty, Some(0.7));
        // One view at 1.6 and two at 0.7: (1.6 + 2 × 0.7) / 3 = 1.0, whichever comes first.
        let f = one.fuse(&two);
        assert!((f.novelty.unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(f.novelty, two.fuse(&one).novelty);
        // A view without a novelty figure leaves the other's.
        let bare = Belief::new(vec![0.6, 0.4], None);
        assert_eq!(bare.fuse(&one).novelty, Some(1.6));
    }

    #[test]
    fn fusing_agreeing_views_sharpens_and_disagreeing_views_flatten() {
        let a = Belief::new(vec![0.6, 0.3, 0.1], Some(2.0));
        let b = Belief::new(vec![0.6, 0.3, 0.1], Some(2.0));
        let f = a.fuse(&b);
        // (0.36, 0.09, 0.01) / 0.46
        assert!((f.proba[0] - 0.36 / 0.46).abs() < 1e-12);
        assert!(f.entropy() < a.entropy());
        assert_eq!(f.views, 2);
        assert_eq!(f.latent_var, Some(1.0));
        let c = Belief::new(vec![0.1, 0.3, 0.6], None);
        let g = a.fuse(&c);
        assert!((g.proba[0] - g.proba[2]).abs() < 1e-12);
    }

    #[test]
    fn uniform_is_the_identity_of_fusion_and_has_maximal_entropy() {
        let u = Belief::uniform(4);
        let a = Belief::new(vec![0.7, 0.1, 0.1, 0.1], None);
        let f = u.fuse(&a);
        for (x, y) in f.proba.iter().zip(&a.proba) {
            assert!((x - y).abs() < 1e-12);
        }
        assert!((u.entropy() - 4f64.ln()).abs() < 1e-12);
        assert!(a.entropy() < u.entropy());
    }

    #[test]
    fn garbage_probabilities_are_cleaned() {
        let b = Belief::new(vec![f64::NAN, -1.0, 2.0], None);
        assert_eq!(b.proba, vec![0.0, 0.0, 1.0]);
        assert_eq!(b.best(), (2, 1.0));
        let z = Belief::new(vec![0.0, 0.0], None);
        assert_eq!(z.proba, vec![0.5, 0.5]);
        assert!((Belief::new(vec![0.5, 0.3, 0.2], None).margin() - 0.2).abs() < 1e-12);
    }
}
