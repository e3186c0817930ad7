//! The report as one HTML page with inline CSS and figures as data URIs.

use std::fmt::Write;

use base64::Engine;

use super::{Block, Report, Table};

/// Escape text for HTML content and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

const STYLE: &str = "\
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:980px;margin:2em auto;\
padding:0 1em;color:#222;line-height:1.5}\
h1{font-size:1.8em;margin-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}\
.meta{color:#555;font-size:.95em}.meta code,pre{background:#f5f5f5;border-radius:4px}\
pre{padding:.7em;overflow-x:auto}code{padding:0 .25em}\
figure{margin:1.5em 0;text-align:center}figure img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{color:#444;font-size:.92em;margin-top:.4em}\
table{border-collapse:collapse;margin:1em 0;font-size:.93em}\
caption{text-align:left;font-weight:600;padding-bottom:.4em}\
th,td{border:1px solid #ccc;padding:.3em .6em;text-align:left}thead th{background:#f0f0f0}\
tbody tr:nth-child(even){background:#fafafa}\
.paper{color:#666;font-style:italic}\
nav ul{columns:2;padding-left:1.2em}";

fn table(out: &mut String, t: &Table) {
    let _ = write!(out, "<table id=\"{}\">", escape(&t.id));
    if !t.caption.is_empty() {
        let _ = write!(out, "<caption>{}</caption>", escape(&t.caption));
    }
    out.push_str("<thead><tr>");
    for (j, h) in t.headers.iter().enumerate() {
        let class = if t.is_paper_column(j) {
            " class=\"paper\""
        } else {
            ""
        };
        let _ = write!(out, "<th scope=\"col\"{class}>{}</th>", escape(h));
    }
    out.push_str("</tr></thead>\n<tbody>\n");
    for r in &t.rows {
        out.push_str("<tr>");
        for (j, c) in r.iter().enumerate() {
            let class = if t.is_paper_column(j) {
                " class=\"paper\""
            } else {
                ""
            };
            let _ = write!(out, "<td{class}>{}</td>", escape(c));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table>\n");
}

pub(crate) fn render(r: &Report) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&r.title),
        escape(&r.title)
    );
    out.push_str("<div class=\"meta\">\n");
    if let Some(seed) = r.seed {
        let _ = writeln!(out, "<p>Seed: <code id=\"seed\">{seed}</code></p>");
    }
    if let Some(cmd) = &r.command_line {
        let _ = writeln!(
            out,
            "<p>Command:</p><pre id=\"command-line\">{}</pre>",
            escape(cmd)
        );
    }
    for (k, v) in &r.meta {
        let _ = writeln!(out, "<p>{}: {}</p>", escape(k), escape(v));
    }
    out.push_str("</div>\n");

    let sections: Vec<(&str, &str)> = r
        .blocks
        .iter()
        .filter_map(|b| match b {
            Block::Heading { level: 2, text, id } => Some((text.as_str(), id.as_str())),
            _ => None,
        })
        .collect();
    if sections.len() > 1 {
        out.push_str("<nav><ul>\n");
        for (text, id) in sections {
            let _ = writeln!(
                out,
                "<li><a href=\"#{}\">{}</a></li>",
                escape(id),
                escape(text)
            );
        }
        out.push_str("</ul></nav>\n");
    }

    let b64 = base64::engine::general_purpose::STANDARD;
    for b in &r.blocks {
        match b {
            Block::Heading { level, text, id } => {
                let _ = writeln!(
                    out,
                    "<h{level} id=\"{}\">{}</h{level}>",
                    escape(id),
                    escape(text)
                );
            }
            Block::Paragraph(p) => {
                let _ = writeln!(out, "<p>{}</p>", escape(p));
            }
            Block::Code(c) => {
                let _ = writeln!(out, "<pre>{}</pre>", escape(c));
            }
            Block::Figure(f) => {
                let _ = writeln!(
                    out,
                    "<figure id=\"figure-{id}\"><img id=\"{id}\" alt=\"{alt}\" \
                     src=\"data:image/png;base64,{data}\"><figcaption>{cap}</figcaption></figure>",
                    id = escape(&f.id),
                    alt = escape(&f.alt),
                    data = b64.encode(&f.png),
                    cap = escape(&f.caption),
                );
            }
            Block::Table(t) => table(&mut out, t),
        }
    }
    out.push_str(SELF_CHECK);
    out.push_str("</body>\n</html>\n");
    out
}

/// Run by the browser once everything has loaded: records on `<body>` how many pictures
/// decoded and which tables have no rows, so a headless browser's DOM dump shows whether the
/// page really works (the CI browser test reads these attributes).
const SELF_CHECK: &str = "<script>\nwindow.addEventListener('load', function () {\n\
  var imgs = Array.from(document.images);\n\
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; });\n\
  var empty = Array.from(document.querySelectorAll('table')).filter(function (t) {\n\
    return t.querySelectorAll('tbody tr').length === 0; }).map(function (t) { return t.id; });\n\
  document.body.setAttribute('data-images-total', imgs.length);\n\
  document.body.setAttribute('data-images-loaded', ok.length);\n\
  document.body.setAttribute('data-tables-total', document.querySelectorAll('table').length);\n\
  document.body.setAttribute('data-tables-empty', empty.join(' '));\n\
  document.body.setAttribute('data-checked', 'yes');\n\
});\n</script>\n";
