//! The cheaper training paths give the same answers as the plain ones: inexact Newton steps by
//! conjugate gradients (f64 or f32 products) and chord steps (reused factorisations) find the
//! same mode as pure Newton, the class-parallel factorisation and
//! gradient equal the sequential ones, and the coarse-to-fine optimiser start reaches the same
//! optimum as the default start.

use gpsort_classify::kernel::RbfKernel;
use gpsort_classify::laplace::{NewtonOptions, find_mode, gradient};
use gpsort_classify::{DataOptions, GpClassifier, GpOptions, Mat, Par};
use rand::{RngExt, SeedableRng};

fn problem(n: usize, classes: usize, d: usize, seed: u64) -> (Mat<f64>, Vec<usize>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let y: Vec<usize> = (0..n).map(|_| rng.random_range(0..classes)).collect();
    let x = Mat::from_fn(n, d, |i, j| {
        rng.random_range(-1.0..1.0) + if j % classes == y[i] { 1.2 } else { 0.0 }
    });
    (x, y)
}

#[test]
fn krylov_chord_and_class_parallel_paths_find_the_same_mode_and_gradient() {
    let (x, y) = problem(150, 4, 6, 3);
    let kern = RbfKernel::isotropic(3.0, 1.5);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let newton = NewtonOptions {
        chord: false,
        krylov: false,
        ..Default::default()
    };
    let chord_only = NewtonOptions {
        krylov: false,
        ..Default::default()
    };
    let mut plain = find_mode(k.as_ref(), &y, 4, None, &newton).unwrap();
    let mut chord = find_mode(k.as_ref(), &y, 4, None, &chord_only).unwrap();
    let mut krylov = find_mode(k.as_ref(), &y, 4, None, &NewtonOptions::default()).unwrap();
    let other_precision = NewtonOptions {
        cg_f32: !NewtonOptions::default().cg_f32,
        ..Default::default()
    };
    let mut other = find_mode(k.as_ref(), &y, 4, None, &other_precision).unwrap();
    let par2 = NewtonOptions {
        par: Par::rayon(2),
        ..Default::default()
    };
    let mut threaded = find_mode(k.as_ref(), &y, 4, None, &par2).unwrap();
    assert!(
        chord.factorisations < plain.factorisations,
        "chord steps should save factorisations: {} vs {}",
        chord.factorisations,
        plain.factorisations
    );
    // Inexact Newton by CG factorises only at the mode.
    assert_eq!(krylov.factorisations, 1);
    assert!(krylov.cg_products > 0);
    assert_eq!(other.factorisations, 1);
    for c in 0..4 {
        for i in 0..x.nrows() {
            assert!((plain.f[(i, c)] - chord.f[(i, c)]).abs() < 1e-8);
            assert!((plain.f[(i, c)] - krylov.f[(i, c)]).abs() < 1e-8);
            assert!((plain.f[(i, c)] - other.f[(i, c)]).abs() < 1e-8);
            assert!((krylov.f[(i, c)] - threaded.f[(i, c)]).abs() < 1e-12);
        }
    }
    assert!((plain.logq - chord.logq).abs() < 1e-9 * plain.logq.abs());
    assert!((plain.logq - krylov.logq).abs() < 1e-9 * plain.logq.abs());
    assert!((plain.logq - other.logq).abs() < 1e-9 * plain.logq.abs());
    assert!((krylov.logq - threaded.logq).abs() < 1e-12 * krylov.logq.abs());
    let g_plain = gradient(x.as_ref(), &kern, k.as_ref(), &mut plain, Par::Seq).unwrap();
    let g_chord = gradient(x.as_ref(), &kern, k.as_ref(), &mut chord, Par::Seq).unwrap();
    let g_kry = gradient(x.as_ref(), &kern, k.as_ref(), &mut krylov, Par::Seq).unwrap();
    let g_f32 = gradient(x.as_ref(), &kern, k.as_ref(), &mut other, Par::Seq).unwrap();
    let g_thr = gradient(x.as_ref(), &kern, k.as_ref(), &mut threaded, Par::rayon(2)).unwrap();
    for j in 0..g_plain.len() {
        assert!((g_plain[j] - g_chord[j]).abs() < 1e-6 * (1.0 + g_plain[j].abs()));
        assert!((g_plain[j] - g_kry[j]).abs() < 1e-6 * (1.0 + g_plain[j].abs()));
        assert!((g_plain[j] - g_f32[j]).abs() < 1e-6 * (1.0 + g_plain[j].abs()));
        assert!((g_kry[j] - g_thr[j]).abs() < 1e-10 * (1.0 + g_kry[j].abs()));
    }
}

/// When CG runs out of products the remaining steps are factorised, and the mode is the same.
#[test]
fn krylov_falls_back_to_factorised_steps() {
    let (x, y) = problem(120, 3, 5, 7);
    let kern = RbfKernel::isotropic(4.0, 1.0);
    let k = kern.gram(x.as_ref(), Par::Seq);
    let starved = NewtonOptions {
        cg_max_iter: 1,
        ..Default::default()
    };
    let direct = NewtonOptions {
        krylov: false,
        ..Default::default()
    };
    let a = find_mode(k.as_ref(), &y, 3, None, &starved).unwrap();
    let b = find_mode(k.as_ref(), &y, 3, None, &direct).unwrap();
    assert!(a.factorisations > 1, "the fallback should factorise");
    for c in 0..3 {
        for i in 0..x.nrows() {
            assert!((a.f[(i, c)] - b.f[(i, c)]).abs() < 1e-8);
        }
    }
    assert!((a.logq - b.logq).abs() < 1e-9 * b.logq.abs());
    // Too few Newton steps: reported, not a wrong answer.
    let short = NewtonOptions {
        max_iter: 2,
        ..Default::default()
    };
    assert!(matches!(
        find_mode(k.as_ref(), &y, 3, None, &short),
        Err(gpsort_classify::ClassifyError::NotConverged { .. })
    ));
}

#[test]
fn coarse_to_fine_start_reaches_the_same_optimum() {
    let (x, y) = problem(240, 3, 4, 11);
    let coarse = GpOptions::default();
    let plain = GpOptions {
        data: DataOptions {
            coarse: false,
            ..DataOptions::default()
        },
        ..GpOptions::default()
    };
    let (a, ra) = GpClassifier::fit(x.as_ref(), &y, 3, &coarse, Par::Seq).unwrap();
    let (b, rb) = GpClassifier::fit(x.as_ref(), &y, 3, &plain, Par::Seq).unwrap();
    assert!(
        (ra.logq - rb.logq).abs() < 1e-4 * rb.logq.abs(),
        "log q {} vs {}",
        ra.logq,
        rb.logq
    );
    for (ta, tb) in a.kernel().theta.iter().zip(&b.kernel().theta) {
        assert!((ta - tb).abs() < 2e-2, "theta {ta} vs {tb}");
    }
    // The coarse start spends fewer full-size evaluations.
    assert!(
        ra.evaluations <= rb.evaluations,
        "{} vs {}",
        ra.evaluations,
        rb.evaluations
    );
}
