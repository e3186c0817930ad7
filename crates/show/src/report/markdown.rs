//! The report as Markdown (GitHub tables), figures linked as files.

use std::fmt::Write;

use super::{Block, Report, Table};

/// A table cell: pipes escaped, line breaks flattened.
fn cell(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('|', "\\|")
        .replace(['\n', '\r'], " ")
}

/// Alt text and link text: brackets would end them early.
fn bracketed(s: &str) -> String {
    s.replace('[', "(")
        .replace(']', ")")
        .replace(['\n', '\r'], " ")
}

fn table(out: &mut String, t: &Table) {
    if !t.caption.is_empty() {
        let _ = writeln!(out, "**{}**\n", t.caption.replace(['\n', '\r'], " "));
    }
    let header: Vec<String> = t
        .headers
        .iter()
        .enumerate()
        .map(|(j, h)| {
            if t.is_paper_column(j) {
                format!("*{}*", cell(h))
            } else {
                cell(h)
            }
        })
        .collect();
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(t.headers.len()));
    for r in &t.rows {
        let cells: Vec<String> = r.iter().map(|c| cell(c)).collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
    out.push('\n');
}

pub(crate) fn render(r: &Report, figure_dir: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# {}\n", r.title);
    if let Some(seed) = r.seed {
        let _ = writeln!(out, "Seed: `{seed}`\n");
    }
    if let Some(cmd) = &r.command_line {
        let _ = writeln!(out, "Command:\n\n```sh\n{cmd}\n```\n");
    }
    for (k, v) in &r.meta {
        let _ = writeln!(out, "{k}: {v}  ");
    }
    if !r.meta.is_empty() {
        out.push('\n');
    }
    let prefix = if figure_dir.is_empty() {
        String::new()
    } else {
        format!("{}/", figure_dir.trim_end_matches('/'))
    };
    for b in &r.blocks {
        match b {
            Block::Heading { level, text, .. } => {
                let _ = writeln!(out, "{} {}\n", "#".repeat(*level as usize), text);
            }
            Block::Paragraph(p) => {
                let _ = writeln!(out, "{p}\n");
            }
            Block::Code(c) => {
                let _ = writeln!(out, "```\n{c}\n```\n");
            }
            Block::Figure(f) => {
                let _ = writeln!(out, "![{}]({prefix}{}.png)\n", bracketed(&f.alt), f.id);
                if !f.caption.is_empty() {
                    let _ = writeln!(out, "*{}*\n", f.caption.replace(['\n', '\r'], " "));
                }
            }
            Block::Table(t) => table(&mut out, t),
        }
    }
    out
}
