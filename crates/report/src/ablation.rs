//! The report's ablation section: the design choices measured one at a time (encoder, codebook
//! size, kernel), and the threshold τ swept on cluttered tables.

use gpsort_show::plots::{LinePlot, LinePoint, LineSeries, XScale, line_plot};
use gpsort_show::report::{Report, Table};
use gpsort_sort::experiment::{PolicyRuns, summarise};

use gpsort_compose::ablation::{Group, Outcome};

use crate::{Result, pct};

/// Write the ablation tables and plots. `subset` says which training views the variants used;
/// `sweep` holds the τ sweep's runs (one per τ) and the calibrated τ.
pub fn section(
    report: &mut Report,
    outcomes: &[Outcome],
    subset: &str,
    sweep: &[PolicyRuns],
    calibrated_tau: f64,
    sweep_scenes: usize,
) -> Result<()> {
    report.section("Ablations: what decides the design");
    let main = outcomes.first().map(|o| o.variant.encoder);
    report.paragraph(&format!(
        "Each variant changes one choice of the main models' design (the first row: {}, \
         isotropic RBF kernel, and the view's shape above the table appended to the code unless \
         the row says otherwise; the paper's design is hard assignment with max pooling and the \
         Bag-of-Words alone), learns its own codebook when its size \
         differs, optimises the GP's hyper-parameters by evidence and the SVM's C and γ by \
         cross-validation, and is scored on every unseen test view. The variants train on \
         {subset}{}.",
        main.map_or("—".to_string(), |e| format!(
            "{}, {} words",
            e.words(),
            outcomes[0].variant.k
        )),
        if subset.starts_with("all") {
            ""
        } else {
            ", so their numbers may sit a little below the main models'"
        }
    ));
    let mut t = Table::new(
        "ablations",
        "One change at a time: recognition of unseen instances",
        &[
            "changes",
            "variant",
            "GP accuracy",
            "GP log-loss",
            "GP ECE",
            "SVM accuracy",
            "GP training",
        ],
    );
    for o in outcomes {
        t.row(&[
            o.variant.group.name().to_string(),
            o.variant.label(),
            pct(&o.gp.accuracy),
            format!("{:.3}", o.gp.log_loss),
            format!("{:.3}", o.gp.ece),
            o.svm.as_ref().map_or("—".into(), |s| pct(&s.accuracy)),
            format!("{:.1?}", o.gp_took),
        ]);
    }
    report.table(t)?;
    codebook_plot(report, outcomes)?;
    tau_sweep(report, sweep, calibrated_tau, sweep_scenes)
}

/// Accuracy against the number of words, for both classifiers.
fn codebook_plot(report: &mut Report, outcomes: &[Outcome]) -> Result<()> {
    // The main design is the first row; it is also the point of its codebook size.
    let base = outcomes
        .first()
        .filter(|o| o.variant.group == Group::Encoder);
    let mut sized: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.variant.group == Group::CodebookSize)
        .chain(base)
        .collect();
    if sized.len() < 2 {
        return Ok(());
    }
    sized.sort_by_key(|o| o.variant.k);
    let point = |x: usize, i: &gpsort_sort::stats::Interval| LinePoint {
        x: x as f64,
        y: i.mean,
        band: Some((i.lo, i.hi)),
    };
    let mut series = vec![LineSeries {
        name: "GP".into(),
        points: sized
            .iter()
            .map(|o| point(o.variant.k, &o.gp.accuracy))
            .collect(),
    }];
    let svm: Vec<LinePoint> = sized
        .iter()
        .filter_map(|o| o.svm.as_ref().map(|s| point(o.variant.k, &s.accuracy)))
        .collect();
    if svm.len() == sized.len() {
        series.push(LineSeries {
            name: "SVM".into(),
            points: svm,
        });
    }
    let img = line_plot(
        &LinePlot {
            title: "Recognition of unseen instances against codebook size".into(),
            x_label: "codebook words".into(),
            y_label: "accuracy".into(),
            series,
            x_scale: XScale::Log2,
            y_range: None,
            marker: None,
        },
        (720, 420),
    )?;
    report.figure(
        "ablation-codebook",
        &img,
        "accuracy against codebook size",
        &format!(
            "{}; bands: Wilson 95% intervals.",
            base.map_or("—".to_string(), |o| o.variant.encoder.words().to_string())
        ),
    )?;
    Ok(())
}

/// GP-IPM's accuracy and effort as τ moves, on cluttered tables.
fn tau_sweep(
    report: &mut Report,
    sweep: &[PolicyRuns],
    calibrated_tau: f64,
    scenes: usize,
) -> Result<()> {
    if sweep.is_empty() {
        return Ok(());
    }
    report.subsection("Threshold τ (GP-IPM, cluttered tables)");
    let mut t = Table::new(
        "tau-sweep",
        &format!("GP-IPM on {scenes} cluttered scenes per τ (calibrated τ = {calibrated_tau:.3})"),
        &["τ", "correct", "actions/object", "observations/object"],
    );
    let mut correct = Vec::new();
    let mut effort = Vec::new();
    for r in sweep {
        let s = summarise(r);
        let tau: f64 = r
            .policy
            .split_once(':')
            .and_then(|(_, v)| v.parse().ok())
            .unwrap_or(f64::NAN);
        t.row(&[
            r.policy
                .split_once(':')
                .map_or(String::new(), |(_, v)| v.to_string()),
            pct(&s.correct),
            format!("{:.2}", s.actions_per_object.mean),
            format!("{:.2}", s.observations_per_object.mean),
        ]);
        correct.push(LinePoint {
            x: tau,
            y: s.correct.mean,
            band: Some((s.correct.lo, s.correct.hi)),
        });
        effort.push(LinePoint {
            x: tau,
            y: s.actions_per_object.mean / 3.0,
            band: None,
        });
    }
    report.table(t)?;
    correct.sort_by(|a, b| a.x.total_cmp(&b.x));
    effort.sort_by(|a, b| a.x.total_cmp(&b.x));
    let img = line_plot(
        &LinePlot {
            title: "GP-IPM against τ, cluttered tables".into(),
            x_label: "τ".into(),
            y_label: "fraction".into(),
            series: vec![
                LineSeries {
                    name: "correctly binned".into(),
                    points: correct,
                },
                LineSeries {
                    name: "actions per object ÷ 3 (the budget)".into(),
                    points: effort,
                },
            ],
            x_scale: XScale::Linear,
            y_range: Some((0.0, 1.05)),
            marker: Some((calibrated_tau, format!("calibrated τ {calibrated_tau:.2}"))),
        },
        (720, 420),
    )?;
    report.figure(
        "ablation-tau",
        &img,
        "GP-IPM accuracy and effort against τ",
        "Bands: 95% intervals over scenes. The vertical line is the τ calibrated on held-out \
         training views.",
    )?;
    Ok(())
}
