//! `gpsort info`: describe point-cloud files the way `pdal info` or `pcl_viewer` do: format,
//! layout, fields, valid and invalid points, bounds of the valid points, viewpoint, and the
//! camera convention the points look like they are in. Depth PNGs are read with
//! `--intrinsics` (and `--depth-scale`, `--rgb`) as `segment` and `classify` read them.

use std::path::{Path, PathBuf};

use anyhow::bail;
use gpsort_cloud::io::{self, FileInfo, Format};
use gpsort_cloud::{Cloud, Viewpoint};
use serde::Serialize;

/// Arguments of `gpsort info`.
#[derive(clap::Args)]
pub struct Args {
    /// PCD or PLY files, or 16-bit depth PNGs (with --intrinsics).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    input: super::input::SceneArgs,
    /// Print one JSON array (one object per file) instead of text.
    #[arg(long)]
    json: bool,
}

/// What `gpsort info` says about one file.
#[derive(Serialize)]
struct Report {
    file: String,
    /// `PCD` or `PLY`.
    format: String,
    /// The DATA (PCD) or `format` (PLY) encoding.
    encoding: String,
    /// PCD's VERSION line, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    version: Option<String>,
    /// Format, version and encoding in words, for the text output.
    #[serde(skip)]
    summary: String,
    width: usize,
    height: usize,
    organized: bool,
    points: usize,
    valid: usize,
    invalid: usize,
    fields: Vec<FieldReport>,
    /// Per-point channels as gpsort sees them (colour, normals, labels, ...).
    channels: Vec<String>,
    bounds: Option<Bounds>,
    viewpoint: Viewpoint,
    /// The camera convention the points are in (`camera`, `camera-gl`, `z-up`), or null when
    /// it cannot be told from them.
    frame: Option<&'static str>,
    /// Why.
    frame_reason: String,
}

#[derive(Serialize)]
struct FieldReport {
    name: String,
    /// PCD-style TYPE letter and SIZE, e.g. `F4`.
    #[serde(rename = "type")]
    kind: String,
    count: usize,
}

#[derive(Serialize)]
struct Bounds {
    min: [f32; 3],
    max: [f32; 3],
}

/// `info` is `None` for a depth PNG.
fn report(path: &Path, cloud: &Cloud, info: Option<&FileInfo>, frame: FrameGuess) -> Report {
    let (format, encoding, version, summary) = match info.map(|i| &i.format) {
        Some(f @ Format::Pcd { encoding, version }) => (
            "PCD",
            encoding.keyword(),
            Some(version.clone()).filter(|v| !v.is_empty()),
            f.to_string(),
        ),
        Some(f @ Format::Ply { encoding }) => ("PLY", encoding.keyword(), None, f.to_string()),
        None => (
            "PNG",
            "16-bit greyscale depth",
            None,
            "PNG 16-bit greyscale depth, unprojected with the intrinsics".to_string(),
        ),
    };
    let fields = info
        .map(|i| i.fields.as_slice())
        .unwrap_or_default()
        .iter()
        .map(|f| FieldReport {
            name: f.name.clone(),
            kind: format!("{}{}", io::pcd::type_letter(f.scalar), f.scalar.size()),
            count: f.count,
        })
        .collect();
    let mut channels = vec!["xyz".to_owned()];
    if cloud.rgba().is_some() {
        channels.push(format!("colour ({:?})", cloud.rgb_storage()));
    }
    if let Some(n) = cloud.normals() {
        let valid = n.valid.iter().filter(|&&v| v).count();
        let curv = if n.curvature.is_some() {
            " and curvature"
        } else {
            ""
        };
        channels.push(format!("normals{curv} ({valid} valid)"));
    }
    if let Some(l) = cloud.labels() {
        let mut distinct = l.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        channels.push(format!("labels ({} distinct)", distinct.len()));
    }
    if cloud.intensity().is_some() {
        channels.push("intensity".into());
    }
    for e in cloud.extra_fields() {
        channels.push(format!("extra `{}`", e.name));
    }
    Report {
        file: path.display().to_string(),
        format: format.into(),
        encoding: encoding.into(),
        version,
        summary,
        width: cloud.width(),
        height: cloud.height(),
        organized: cloud.is_organized(),
        points: cloud.len(),
        valid: cloud.valid_count(),
        invalid: cloud.len() - cloud.valid_count(),
        fields,
        channels,
        bounds: cloud.bounds().map(|(min, max)| Bounds { min, max }),
        viewpoint: cloud.viewpoint(),
        frame: frame.0,
        frame_reason: frame.1,
    }
}

/// The convention of the points and why: the `--frame` given, or detected.
type FrameGuess = (Option<&'static str>, String);

fn print_text(r: &Report) {
    let pct = |n: usize| {
        if r.points == 0 {
            0.0
        } else {
            100.0 * n as f64 / r.points as f64
        }
    };
    println!("{}", r.file);
    println!("  format     {}", r.summary);
    let layout = if r.organized {
        "organized"
    } else {
        "unorganized"
    };
    println!(
        "  size       {} x {} ({layout}, {} points)",
        r.width, r.height, r.points
    );
    let fields: Vec<String> = r
        .fields
        .iter()
        .map(|f| {
            let count = if f.count > 1 {
                format!("x{}", f.count)
            } else {
                String::new()
            };
            format!("{} {}{count}", f.name, f.kind)
        })
        .collect();
    println!("  fields     {}", fields.join(", "));
    println!("  channels   {}", r.channels.join(", "));
    println!("  valid      {} ({:.2} %)", r.valid, pct(r.valid));
    println!("  invalid    {} ({:.2} %)", r.invalid, pct(r.invalid));
    match &r.bounds {
        Some(b) => {
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                let extent = b.max[k] - b.min[k];
                println!(
                    "  {axis}          [{}, {}]  extent {}",
                    b.min[k], b.max[k], extent
                );
            }
        }
        None => println!("  bounds     none (no valid points)"),
    }
    let v = &r.viewpoint;
    match r.frame {
        Some(f) => println!("  frame      {f} ({})", r.frame_reason),
        None => println!("  frame      unknown ({})", r.frame_reason),
    }
    println!(
        "  viewpoint  origin ({}, {}, {})  orientation wxyz ({}, {}, {}, {})",
        v.origin[0],
        v.origin[1],
        v.origin[2],
        v.orientation[0],
        v.orientation[1],
        v.orientation[2],
        v.orientation[3]
    );
}

/// A cloud file with its format, or a depth PNG (no format information).
fn read(input: &super::input::SceneArgs, path: &Path) -> anyhow::Result<(Cloud, Option<FileInfo>)> {
    if super::input::is_png(path) {
        return Ok((input.read_input(path)?.0, None));
    }
    if input.intrinsics.is_some() || input.rgb.is_some() || input.depth_scale.is_some() {
        bail!(
            "{}: --intrinsics, --depth-scale and --rgb apply to a depth PNG; this is a point-cloud file",
            path.display()
        );
    }
    let (cloud, info) = io::read_with_info(path)?;
    Ok((cloud, Some(info)))
}

/// Run `gpsort info`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut reports = Vec::new();
    let mut failed = 0;
    for (i, path) in args.files.iter().enumerate() {
        match read(&args.input, path) {
            Ok((cloud, info)) => {
                let frame = match args.input.convention(path, &cloud) {
                    Ok((c, why)) => (Some(c.name()), why),
                    Err(_) => (None, gpsort_cloud::frame::detect(&cloud).reason),
                };
                let r = report(path, &cloud, info.as_ref(), frame);
                if !args.json {
                    if i > 0 {
                        println!();
                    }
                    print_text(&r);
                }
                reports.push(r);
            }
            Err(e) => {
                // Report every unreadable file, then fail once at the end.
                eprintln!("gpsort: error: {e}");
                failed += 1;
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    }
    if failed > 0 {
        bail!("{failed} of {} files could not be read", args.files.len());
    }
    Ok(())
}
