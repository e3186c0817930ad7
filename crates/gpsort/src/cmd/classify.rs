//! `gpsort classify`: segment a scene, classify every object with a trained model, and show the
//! result — on the terminal (or as JSON), as a colour-coded cloud (PCD and PLY with rgb, which
//! PCL's viewer, CloudCompare and Open3D open) and as a picture.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};
use gpsort_show::{ClassPalette, Label, ObjectView, OrganizedStyle, View, semantic_picture};
use gpsort_sort::bundle::Bundle;
use serde::Serialize;

use crate::study;

/// Arguments of `gpsort classify`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene (PCD or PLY; organized clouds give the sensor-view picture).
    scene: PathBuf,
    /// A model directory written by `gpsort demo` (`OUT/model`).
    #[arg(long)]
    model: PathBuf,
    /// Which classifier of the model to use.
    #[arg(long, default_value = "gp", value_parser = ["gp", "svm"])]
    classifier: String,
    /// Prefix of the outputs: PREFIX.pcd, PREFIX.ply, PREFIX.png (default: the scene's name
    /// with `.classified`, beside it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct ObjectReport {
    id: usize,
    points: usize,
    centroid: [f32; 3],
    class: String,
    probability: f64,
    probabilities: Vec<(String, f64)>,
    latent_variance: Option<f64>,
}

/// Run `gpsort classify`.
pub fn run(args: Args) -> Result<()> {
    let bundle = Bundle::load(&args.model)?;
    let cloud = gpsort_cloud::io::read(&args.scene)?;
    let classes = bundle.classes().to_vec();
    let describer = bundle.describer();
    let model = if args.classifier == "gp" {
        &bundle.gp
    } else {
        &bundle.svm
    };
    let perception = study::pipeline(&describer, model);
    let (seg, detections) = perception
        .detect(&cloud)
        .map_err(|e| anyhow!("{}: {e}", args.scene.display()))?;
    let seg = seg.with_context(|| format!("{}: no valid point", args.scene.display()))?;
    let objects: Vec<ObjectReport> = detections
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let (c, p) = d.belief.best();
            ObjectReport {
                id: i + 1,
                points: d.pixels.len(),
                centroid: d.centroid,
                class: classes[c].clone(),
                probability: p,
                probabilities: classes
                    .iter()
                    .cloned()
                    .zip(d.belief.proba.clone())
                    .collect(),
                latent_variance: d.belief.latent_var,
            }
        })
        .collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&objects)?);
    } else {
        println!("{}: {} objects", args.scene.display(), objects.len());
        for o in &objects {
            let probs: Vec<String> = o
                .probabilities
                .iter()
                .map(|(n, p)| format!("{n} {p:.2}"))
                .collect();
            println!(
                "  #{:<2} {:>6} pts  {:<12} {:.2}   ({})",
                o.id,
                o.points,
                o.class,
                o.probability,
                probs.join(", ")
            );
        }
    }
    let prefix = args.out.clone().unwrap_or_else(|| {
        let stem = args
            .scene
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().to_string());
        args.scene.with_file_name(format!("{stem}.classified"))
    });
    let palette = ClassPalette::new(&classes);
    let table = study::table_indices(&seg);
    let views: Vec<ObjectView> = detections
        .iter()
        .zip(&objects)
        .map(|(d, o)| ObjectView {
            points: &d.pixels,
            label: Label::Class {
                index: d.belief.best().0,
                confidence: Some(o.probability as f32),
            },
            text: format!("{} {:.2}", o.class, o.probability),
        })
        .collect();
    let pairs: Vec<(&[u32], Label)> = views.iter().map(|v| (v.points, v.label)).collect();
    let labels = gpsort_show::labels_from_segments(cloud.len(), &table, &pairs)?;
    let coloured = gpsort_show::export::semantic_cloud(&cloud, &labels, &palette, false)?;
    let with_ext = |ext: &str| {
        let mut p = prefix.clone().into_os_string();
        p.push(ext);
        PathBuf::from(p)
    };
    let (pcd, ply, png) = (with_ext(".pcd"), with_ext(".ply"), with_ext(".png"));
    gpsort_cloud::io::write(&pcd, &coloured)?;
    gpsort_cloud::io::write(&ply, &coloured)?;
    let view = if cloud.is_organized() {
        View::Sensor(OrganizedStyle::default())
    } else {
        return Err(anyhow!(
            "{}: the picture needs an organized cloud; the coloured clouds were written to {} and {}",
            args.scene.display(),
            pcd.display(),
            ply.display()
        ));
    };
    let img = semantic_picture(&cloud, &table, &views, &palette, view, 13.0)?;
    img.write_png(&png)?;
    eprintln!(
        "wrote {}, {}, {}",
        pcd.display(),
        ply.display(),
        png.display()
    );
    Ok(())
}
