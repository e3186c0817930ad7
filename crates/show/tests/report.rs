//! The report: every figure is inlined as a PNG that decodes, every table has a head and its
//! rows, the Markdown has the same tables and its figures beside it.

mod common;

use base64::Engine;
use common::out_dir;
use gpsort_cloud::Rgba;
use gpsort_show::Image;
use gpsort_show::plots::{CellShading, ConfusionMatrix, confusion_matrix};
use gpsort_show::report::{Comparison, Report, Table};

fn sample_report() -> Report {
    let mut r = Report::new("gpsort demo <quick>");
    r.seed(42)
        .command_line("gpsort demo --quick --out out & more")
        .meta("version", "0.1.0");
    r.section("Recognition")
        .paragraph("Rates on unseen instances; paper values beside ours.");
    r.comparison(
        "rates",
        "Overall recognition rate",
        &[
            Comparison::new("SVM", Some("75%"), "77.0%", ""),
            Comparison::new("GP", Some("79%"), "81.5%", "a|b"),
            Comparison::new("GP, ARD", None, "83.0%", "beyond the paper"),
        ],
    )
    .unwrap();
    let m = ConfusionMatrix {
        title: "GP".into(),
        classes: vec!["mug".into(), "bowl".into()],
        counts: vec![vec![8, 2], vec![1, 9]],
        shading: CellShading::RowFraction,
    };
    let hm = confusion_matrix(&m, (420, 320)).unwrap();
    r.figure(
        "fig-gp-confusion",
        &hm.image,
        "Confusion matrix of the GP",
        "Figure 4",
    )
    .unwrap();
    r.section("Sorting");
    let mut t = Table::new("table-i", "Table I", &["policy", "paper", "ours"]);
    t.row(&["random", "8/14", "8.1/14"])
        .row(&["gp-ipm", "12/14", "12.6/14"]);
    r.table(t).unwrap();
    let img = Image::new(30, 20, Rgba::rgb(228, 26, 28)).unwrap();
    r.figure(
        "scene",
        &img,
        "A scene <coloured> by class",
        "Figure 2 style",
    )
    .unwrap();
    r
}

/// The values of `attr="…"` on every tag `tag` in `html`.
fn attrs<'a>(html: &'a str, tag: &str, attr: &str) -> Vec<Option<&'a str>> {
    html.split(&format!("<{tag} "))
        .skip(1)
        .map(|rest| {
            let head = &rest[..rest.find('>').unwrap()];
            head.split(&format!("{attr}=\""))
                .nth(1)
                .map(|v| &v[..v.find('"').unwrap()])
        })
        .collect()
}

#[test]
fn html_inlines_every_figure_as_a_decodable_png() {
    let r = sample_report();
    let html = r.to_html().unwrap();
    let srcs = attrs(&html, "img", "src");
    assert_eq!(srcs.len(), 2);
    let b64 = base64::engine::general_purpose::STANDARD;
    for (src, fig) in srcs.iter().zip(r.figures()) {
        let data = src
            .unwrap()
            .strip_prefix("data:image/png;base64,")
            .expect("a PNG data URI");
        let png = b64.decode(data).unwrap();
        assert_eq!(png, fig.png);
        let img = Image::from_png(&png).unwrap();
        assert!(img.width() > 0);
    }
    assert_eq!(
        attrs(&html, "img", "alt"),
        vec![
            Some("Confusion matrix of the GP"),
            Some("A scene &lt;coloured&gt; by class")
        ]
    );
    assert_eq!(
        attrs(&html, "img", "id"),
        vec![Some("fig-gp-confusion"), Some("scene")]
    );
    // Text is escaped; the seed and the command line are shown.
    assert!(html.contains("<title>gpsort demo &lt;quick&gt;</title>"));
    assert!(html.contains("<code id=\"seed\">42</code>"));
    assert!(html.contains("gpsort demo --quick --out out &amp; more"));
    assert!(!html.contains("<quick>"));
}

#[test]
fn every_html_table_has_head_body_and_its_rows() {
    let html = sample_report().to_html().unwrap();
    let tables: Vec<&str> = html
        .split("<table ")
        .skip(1)
        .map(|t| &t[..t.find("</table>").unwrap()])
        .collect();
    assert_eq!(tables.len(), 2);
    let expect_rows = [3, 2];
    let expect_cols = [4, 3];
    for ((t, rows), cols) in tables.iter().zip(expect_rows).zip(expect_cols) {
        let head = &t[t.find("<thead>").unwrap()..t.find("</thead>").unwrap()];
        assert_eq!(head.matches("<th ").count(), cols);
        let body = &t[t.find("<tbody>").unwrap()..t.find("</tbody>").unwrap()];
        assert_eq!(body.matches("<tr>").count(), rows);
        assert_eq!(body.matches("<td").count(), rows * cols);
    }
    // The paper column is marked as such.
    assert!(tables[0].contains("<th scope=\"col\" class=\"paper\">paper</th>"));
    assert!(tables[0].contains("<td class=\"paper\">—</td>"));
}

#[test]
fn markdown_has_the_tables_and_the_figures_beside_it() {
    let dir = out_dir("report");
    let r = sample_report();
    let written = r.write(&dir.path).unwrap();
    let md = std::fs::read_to_string(&written.markdown).unwrap();
    // Tables: header, separator, then one line per row.
    let blocks: Vec<Vec<&str>> = md
        .split("\n\n")
        .map(|b| b.lines().collect::<Vec<_>>())
        .filter(|l| l.first().is_some_and(|x| x.starts_with('|')))
        .collect();
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[0].len(), 2 + 3);
    assert_eq!(blocks[1].len(), 2 + 2);
    assert_eq!(blocks[0][1], "|---|---|---|---|");
    assert!(
        blocks[0].iter().any(|l| l.contains("a\\|b")),
        "pipes in cells are escaped"
    );
    // Every line has four cells: five unescaped pipes.
    for l in &blocks[0] {
        let pipes = l.replace("\\|", "").matches('|').count();
        assert_eq!(pipes, 5, "{l}");
    }
    // Each figure is linked and its file decodes.
    assert_eq!(written.figures.len(), 2);
    for (f, path) in r.figures().zip(&written.figures) {
        assert!(md.contains(&format!("]({}.png)", f.id)));
        assert_eq!(path.parent(), written.markdown.parent());
        Image::read_png(path).unwrap();
    }
    assert!(md.contains("Seed: `42`"));
    // The HTML is written too and is the same page as to_html.
    assert_eq!(
        std::fs::read_to_string(&written.html).unwrap(),
        r.to_html().unwrap()
    );
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(&dir.path)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| n.ends_with(".png") || n == "report.md" || n == "report.html"),
        "{names:?}"
    );
}
