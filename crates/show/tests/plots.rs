//! The charts, checked on their decoded PNG pixels.

mod common;

use common::{luma, out_dir, through_png};
use gpsort_cloud::Rgba;
use gpsort_show::Rect;
use gpsort_show::plots::*;

fn names() -> Vec<String> {
    ["bottle", "juice_box", "milk_carton", "bowl", "mug"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

fn count_differing(img: &gpsort_show::Image, r: Rect, bg: Rgba) -> usize {
    let mut n = 0;
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            if img.pixel(x, y).is_some_and(|p| p != bg) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn confusion_cells_darken_with_count_and_carry_text() {
    let dir = out_dir("plots");
    let counts = vec![
        vec![12, 3, 0, 1, 0],
        vec![2, 9, 4, 0, 1],
        vec![0, 5, 11, 0, 0],
        vec![0, 0, 0, 15, 1],
        vec![1, 0, 0, 3, 12],
    ];
    for shading in [CellShading::RowFraction, CellShading::Count] {
        let m = ConfusionMatrix {
            title: "GP".into(),
            classes: names(),
            counts: counts.clone(),
            shading,
        };
        let hm = confusion_matrix(&m, (760, 600)).unwrap();
        let img = through_png(&hm.image, &dir, &format!("confusion_{shading:?}.png"));
        let corner = |i: usize, j: usize| {
            let r = hm.cells[i][j];
            img.pixel(r.x0 + 3, r.y0 + 3).unwrap()
        };
        // Within each row, more samples = darker cell; equal counts, equal colour.
        for i in 0..5 {
            for j in 0..5 {
                for jj in 0..5 {
                    let (a, b) = (counts[i][j], counts[i][jj]);
                    let (la, lb) = (luma(corner(i, j)), luma(corner(i, jj)));
                    if a > b {
                        assert!(la < lb, "{shading:?} row {i}: {a} vs {b} gave {la} vs {lb}");
                    } else if a == b {
                        assert_eq!(la, lb);
                    }
                }
            }
        }
        // Every cell has its count (and percentage) written in it.
        for i in 0..5 {
            for j in 0..5 {
                let r = hm.cells[i][j];
                let inner = Rect::new(r.x0 + 2, r.y0 + 2, r.width() - 4, r.height() - 4);
                let ink = count_differing(&img, inner, corner(i, j));
                assert!(ink > 15, "cell {i},{j} has only {ink} text pixels");
            }
        }
    }
    if let CellShading::Count = CellShading::Count {
        // With count shading, colour order follows counts across the whole matrix too.
        let m = ConfusionMatrix {
            title: "SVM".into(),
            classes: names(),
            counts: counts.clone(),
            shading: CellShading::Count,
        };
        let hm = confusion_matrix(&m, (760, 600)).unwrap();
        let at = |i: usize, j: usize| {
            let r = hm.cells[i][j];
            luma(hm.image.pixel(r.x0 + 3, r.y0 + 3).unwrap())
        };
        assert!(at(3, 3) < at(0, 0) && at(0, 0) < at(2, 1) && at(2, 1) < at(0, 1));
    }
}

#[test]
fn reliability_diagram_draws_series_and_diagonal() {
    let dir = out_dir("plots");
    // A classifier that is over-confident: 90% sure, 60% right.
    let conf: Vec<f64> = (0..200).map(|i| 0.35 + 0.6 * (i as f64 / 199.0)).collect();
    let ok: Vec<bool> = (0..200).map(|i| (i * 7) % 10 < 6).collect();
    let gp = ReliabilitySeries {
        name: "GP".into(),
        bins: reliability_bins(&conf, &ok, 10).unwrap(),
        ece: Some(0.123),
    };
    let svm_ok: Vec<bool> = conf
        .iter()
        .enumerate()
        .map(|(i, c)| (i as f64 * 0.618).fract() < *c)
        .collect();
    let svm = ReliabilitySeries {
        name: "SVM".into(),
        bins: reliability_bins(&conf, &svm_ok, 10).unwrap(),
        ece: None,
    };
    let img = reliability_diagram("Calibration", &[gp, svm], (700, 640)).unwrap();
    let img = through_png(&img, &dir, "reliability.png");
    // The series colours are in the picture.
    let has = |c: Rgba| {
        img.as_raw()
            .chunks(3)
            .filter(|p| p == &[c.r, c.g, c.b])
            .count()
    };
    let c0 = gpsort_show::palette::instance_colour(0);
    let c1 = gpsort_show::palette::instance_colour(1);
    assert!(has(c0) > 50 && has(c1) > 50);
    // The diagonal: grey pixels run from lower left to upper right.
    let grey = |x: i64, y: i64| {
        (y - 3..=y + 3).any(|yy| {
            img.pixel(x, yy)
                .is_some_and(|p| p.r == p.g && p.g == p.b && p.r > 90 && p.r < 160)
        })
    };
    let w = img.width() as i64;
    let top_h = (640.0 * 0.7) as i64;
    // Find the diagonal between the plot's lower left and upper right corners by scanning rows.
    let mid_hits = (0..w).filter(|&x| grey(x, top_h / 2)).count();
    assert!(mid_hits > 0, "no diagonal crossing the middle row");
    assert!(reliability_diagram("x", &[], (700, 640)).is_err());
}

#[test]
fn strip_plot_marks_right_and_wrong() {
    let dir = out_dir("plots");
    let mut pts = Vec::new();
    for c in 0..5 {
        for i in 0..30 {
            let conf = 0.3 + 0.7 * ((i * 13 + c * 7) % 30) as f64 / 30.0;
            pts.push(StripPoint {
                category: c,
                confidence: conf,
                correct: conf > 0.5 && i % 4 != 0,
            });
        }
    }
    let img = confidence_strip("Figure 5", &names(), &pts, Some(0.7), (800, 480)).unwrap();
    let img = through_png(&img, &dir, "strip.png");
    let greenish = img
        .as_raw()
        .chunks(3)
        .filter(|p| p[1] > 120 && p[0] < 120 && p[2] < 140)
        .count();
    let reddish = img
        .as_raw()
        .chunks(3)
        .filter(|p| p[0] > 180 && p[1] < 80 && p[2] < 80)
        .count();
    assert!(
        greenish > 200 && reddish > 100,
        "green {greenish}, red {reddish}"
    );
    let bad = [StripPoint {
        category: 9,
        confidence: 0.5,
        correct: true,
    }];
    assert!(confidence_strip("x", &names(), &bad, None, (800, 480)).is_err());
}

#[test]
fn bars_are_as_tall_as_their_values() {
    let dir = out_dir("plots");
    let b = GroupedBars {
        title: "Table I, cluttered".into(),
        groups: vec!["uncluttered".into(), "cluttered".into()],
        series: vec![
            BarSeries {
                name: "random".into(),
                values: vec![0.60, 0.57],
                ci: Some(vec![(0.55, 0.65), (0.50, 0.64)]),
                paper: Some(vec![None, Some(8.0 / 14.0)]),
            },
            BarSeries {
                name: "gp-ipm".into(),
                values: vec![0.90, 0.86],
                ci: Some(vec![(0.86, 0.94), (0.80, 0.91)]),
                paper: Some(vec![None, Some(12.0 / 14.0)]),
            },
        ],
        y_label: "objects correctly binned".into(),
        y_range: Some((0.0, 1.0)),
    };
    let img = grouped_bars(&b, (700, 480)).unwrap();
    let img = through_png(&img, &dir, "bars.png");
    let height_of = |c: Rgba| {
        // Tallest run of the series colour in any column.
        (0..img.width() as i64)
            .map(|x| {
                (0..img.height() as i64)
                    .filter(|&y| img.pixel(x, y) == Some(c))
                    .count()
            })
            .max()
            .unwrap()
    };
    let (h0, h1) = (
        height_of(gpsort_show::palette::instance_colour(0)),
        height_of(gpsort_show::palette::instance_colour(1)),
    );
    // 0.90 / 0.60 = 1.5 (whiskers cover a few pixels of each bar; allow for that).
    let ratio = h1 as f64 / h0 as f64;
    assert!((ratio - 1.5).abs() < 0.12, "bar heights {h0} {h1}");
    let mut bad = b.clone();
    bad.series[0].values.pop();
    assert!(grouped_bars(&bad, (700, 480)).is_err());
}

#[test]
fn line_plot_band_and_log_axis() {
    let dir = out_dir("plots");
    let mk = |name: &str, off: f64| LineSeries {
        name: name.into(),
        points: [32.0, 64.0, 128.0, 256.0, 512.0, 1024.0]
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let y = 0.6 + off + 0.05 * i as f64;
                LinePoint {
                    x,
                    y,
                    band: Some((y - 0.04, y + 0.04)),
                }
            })
            .collect(),
    };
    let p = LinePlot {
        title: "Codebook size".into(),
        x_label: "words".into(),
        y_label: "recognition rate".into(),
        series: vec![mk("GP", 0.05), mk("SVM", 0.0)],
        x_scale: XScale::Log2,
        y_range: None,
        marker: Some((256.0, "chosen".into())),
    };
    let img = line_plot(&p, (700, 460)).unwrap();
    let img = through_png(&img, &dir, "lines.png");
    let c0 = gpsort_show::palette::instance_colour(0);
    // The band is the series colour mixed 20% over white: lighter than the line, same hue.
    let band = img
        .as_raw()
        .chunks(3)
        .filter(|p| {
            let d = |a: u8, b: u8| (a as i32 - b as i32).abs();
            let want = |c: u8| (255.0 - (255.0 - c as f64) * 0.2) as u8;
            d(p[0], want(c0.r)) <= 3 && d(p[1], want(c0.g)) <= 3 && d(p[2], want(c0.b)) <= 3
        })
        .count();
    assert!(band > 500, "band pixels {band}");
    let mut bad = p.clone();
    bad.series[0].points[0].x = 0.0;
    assert!(line_plot(&bad, (700, 460)).is_err());
    assert!(line_plot(&p, (10, 10)).is_err());
}
