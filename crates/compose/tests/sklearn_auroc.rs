//! The instance-weighted novelty AUROC of `novelty_trade` against scikit-learn's
//! `roc_auc_score` with each view weighted by one over its instance's views, computed at test
//! time on random sets with ties. Without python3 + scikit-learn the test skips, except under
//! CI (env `CI` set) where it fails.

use gpsort_compose::novelty_trade::{ScoredView, auroc};
use rand::{RngExt, SeedableRng};

const SCRIPT: &str = r#"
import json, sys
from sklearn.metrics import roc_auc_score
for s in json.load(open(sys.argv[1])):
    print(roc_auc_score(s["y"], s["score"], sample_weight=s["w"]))
"#;

/// A random labelled set: instances with 1–6 views, novelties on a coarse grid (ties).
fn random_set(rng: &mut rand_chacha::ChaCha8Rng) -> Vec<ScoredView> {
    let mut views = Vec::new();
    let instances = rng.random_range(3..25);
    for k in 0..instances {
        // At least one of each kind.
        let in_class = k == 0 || (k != 1 && rng.random_bool(0.6));
        let shift = if in_class { 0.0 } else { 0.3 };
        for _ in 0..rng.random_range(1..7) {
            let novelty = (rng.random_range(0.5..1.5f64) + shift) * 10.0;
            views.push(ScoredView {
                instance: format!("i{k}"),
                in_class,
                novelty: novelty.round() / 10.0,
                top_right: in_class,
            });
        }
    }
    views
}

#[test]
fn novelty_auroc_agrees_with_scikit_learn() {
    let Some(python) = gpsort_peers::python_with("sklearn") else {
        gpsort_peers::missing("python3 with scikit-learn", "pip install scikit-learn");
        return;
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2016);
    let sets: Vec<Vec<ScoredView>> = (0..20).map(|_| random_set(&mut rng)).collect();
    let input: Vec<serde_json::Value> = sets
        .iter()
        .map(|views| {
            let per = |name: &str| views.iter().filter(|v| v.instance == name).count() as f64;
            serde_json::json!({
                // scikit-learn's positive class is the out-of-class one (higher is more novel).
                "y": views.iter().map(|v| u8::from(!v.in_class)).collect::<Vec<_>>(),
                "score": views.iter().map(|v| v.novelty).collect::<Vec<_>>(),
                "w": views.iter().map(|v| 1.0 / per(&v.instance)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sets.json");
    std::fs::write(&path, serde_json::to_string(&input).unwrap()).unwrap();
    let out = gpsort_peers::run_script(python, SCRIPT, &path);
    let theirs: Vec<f64> = String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect();
    assert_eq!(theirs.len(), sets.len());
    for (views, sk) in sets.iter().zip(&theirs) {
        let ours = auroc(views).unwrap();
        assert!((ours - sk).abs() < 1e-9, "ours {ours}, scikit-learn {sk}");
    }
}
