//! The encoders against a brute-force reference written from the definitions, on the real
//! FPFH of the committed PCL reference clusters: the nearest word of every descriptor must be
//! the brute-force one (squared distances in f64, ties to the lower index) and the LLC codes
//! must agree to 1e-5.

mod common;

use gpsort_features::{Codebook, Encoder};

/// Every FPFH row of the four reference clusters, in file order.
fn real_descriptors() -> Vec<[f32; 33]> {
    let mut all = Vec::new();
    for name in [
        "full_learn33_obj5",
        "full_learn24_obj4",
        "v5_learn0_obj2",
        "v5_learn39_obj5",
    ] {
        all.extend(common::reference(name).fpfh);
    }
    all
}

fn d2(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum()
}

/// The `m` nearest words, nearest first, ties to the lower index.
fn nearest(words: &[[f32; 33]], x: &[f32; 33], m: usize) -> Vec<usize> {
    let mut d: Vec<(f64, usize)> = words.iter().map(|w| (d2(w, x), 0)).collect();
    for (i, p) in d.iter_mut().enumerate() {
        p.1 = i;
    }
    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    d.truncate(m);
    d.into_iter().map(|p| p.1).collect()
}

/// Wang et al.'s approximate LLC weights, by Gaussian elimination with partial pivoting.
fn llc(words: &[[f32; 33]], x: &[f32; 33], near: &[usize], beta: f64) -> Vec<f64> {
    let m = near.len();
    let z: Vec<Vec<f64>> = near
        .iter()
        .map(|&i| (0..33).map(|d| words[i][d] as f64 - x[d] as f64).collect())
        .collect();
    let mut a = vec![vec![0.0; m + 1]; m];
    for i in 0..m {
        for j in 0..m {
            a[i][j] = (0..33).map(|d| z[i][d] * z[j][d]).sum();
        }
        a[i][m] = 1.0;
    }
    let trace: f64 = (0..m).map(|i| a[i][i]).sum();
    for (i, row) in a.iter_mut().enumerate() {
        row[i] += beta * trace;
    }
    for c in 0..m {
        let p = (c..m)
            .max_by(|&r, &s| a[r][c].abs().total_cmp(&a[s][c].abs()))
            .unwrap();
        a.swap(c, p);
        for r in 0..m {
            if r != c {
                let f = a[r][c] / a[c][c];
                for j in c..=m {
                    a[r][j] -= f * a[c][j];
                }
            }
        }
    }
    let w: Vec<f64> = (0..m).map(|i| a[i][m] / a[i][i]).collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|v| v / s).collect()
}

fn normalised(code: Vec<f64>) -> Vec<f64> {
    let n = code.iter().map(|v| v * v).sum::<f64>().sqrt();
    code.into_iter().map(|v| v / n).collect()
}

#[test]
fn encoders_match_brute_force_on_real_fpfh() {
    let all = real_descriptors();
    assert!(all.len() > 10_000);
    // Words: every 53rd descriptor (256 of them). Descriptors that are words, and duplicate
    // descriptors, make exact ties: both sides must break them towards the lower index.
    let words: Vec<[f32; 33]> = all.iter().step_by(53).take(256).copied().collect();
    assert_eq!(words.len(), 256);
    let cb = Codebook::from_words(words.iter().flatten().copied().collect(), 33).unwrap();

    // One view per cluster-sized chunk, so blocks of every length are exercised.
    let mut hard_checked = 0;
    for view in all.chunks(1999) {
        let rows: Vec<f32> = view.iter().flatten().copied().collect();
        let (mut sum, mut max) = (vec![0.0; 256], vec![0.0; 256]);
        let (mut lsum, mut lmax) = (vec![0.0; 256], vec![0.0; 256]);
        for x in view {
            let n5 = nearest(&words, x, 5);
            sum[n5[0]] += 1.0;
            max[n5[0]] = 1.0;
            for (&i, w) in n5.iter().zip(llc(&words, x, &n5, 1e-4)) {
                lsum[i] += w;
                lmax[i] = f64::max(lmax[i], w);
            }
            hard_checked += 1;
        }
        for (enc, want, tol) in [
            (
                "hard-sqrt",
                normalised(sum.iter().map(|c: &f64| c.sqrt()).collect()),
                1e-6,
            ),
            ("hard-sum", normalised(sum), 1e-6),
            ("hard-max", normalised(max), 1e-6),
            ("llc-sum", normalised(lsum), 1e-5),
            ("llc-max", normalised(lmax), 1e-5),
        ] {
            let got = enc.parse::<Encoder>().unwrap().encode(&cb, &rows).unwrap();
            for (w, (g, e)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (*g as f64 - e).abs() <= tol,
                    "{enc}: word {w}: {g} vs brute force {e}"
                );
            }
        }
    }
    assert_eq!(hard_checked, all.len());

    // Descriptor by descriptor, the hard encoder's word is the brute-force nearest word.
    for x in all.iter().step_by(7) {
        let code = Encoder::HardSum.encode(&cb, x).unwrap();
        let got = code.iter().position(|&v| v == 1.0).unwrap();
        assert_eq!(got, nearest(&words, x, 1)[0]);
    }
}

/// A view of several chunks is searched on the rayon pool; its code must not depend on how
/// many threads there are, to the bit, for every encoder (the chunks' codes are combined in
/// order, whatever finished first).
#[test]
fn codes_do_not_depend_on_the_number_of_threads() {
    let all = real_descriptors();
    let words: Vec<f32> = all
        .iter()
        .step_by(53)
        .take(256)
        .flatten()
        .copied()
        .collect();
    let cb = Codebook::from_words(words, 33).unwrap();
    // The largest 5 mm object views have ≈ 3000 descriptors: several chunks.
    let rows: Vec<f32> = all.iter().take(3001).flatten().copied().collect();
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    for enc in ["hard-max", "hard-sum", "hard-sqrt", "llc-max", "llc-sum"] {
        let e: Encoder = enc.parse().unwrap();
        let one = pool(1).install(|| e.encode(&cb, &rows).unwrap());
        for threads in [2, 3, 8] {
            let many = pool(threads).install(|| e.encode(&cb, &rows).unwrap());
            assert!(
                one.iter()
                    .zip(&many)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{enc}: {threads} threads differ from one"
            );
        }
    }
}
