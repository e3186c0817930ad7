//! The demo's "Real data" section: the demo's model on the real object views of
//! `<real>/objects` (labelled; scored as `gpsort eval recognition` scores them) and on the
//! real scenes of `<real>/scenes` (no labels: shown, not scored), labelled real table tops such
//! as `data/mosd` (each object judged against its category), a picture of each, and
//! the simulated numbers beside the real ones, each labelled with what it was measured on.
//!
//! It costs seconds: a few dozen views and a few scenes, described and classified once per
//! classifier.

use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;
use gpsort_cloud::io::scene::SceneOptions;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::labelled::{self, LabelledView, ViewSource};
use gpsort_compose::pieces::{self, Recognition, TrueCategories};
use gpsort_compose::recognition::Evaluation;
use gpsort_compose::scorecard::{Scorecard, UNKNOWN, ViewOutcome};
use gpsort_segment::Segmentation;
use gpsort_segment::eval::mosd_truth;
use gpsort_show::camera::{Camera, Intrinsics};
use gpsort_show::report::{Report, Table};
use gpsort_show::{ClassPalette, Label, ObjectView, OrganizedStyle, SplatStyle, View};

use gpsort_compose::progress::Progress;
use gpsort_compose::real::{Recognised, recognise};

use crate::{ReportError, Result, percent};
use gpsort_compose::study;

/// Bootstrap resamples of the section's intervals.
const RESAMPLES: usize = 2000;

/// Add the section on the real data under `root` (the repository's `data/real` layout) and the
/// labelled real table tops of `clutter_dir` (the repository's `data/mosd`); without `root`
/// the section says so and adds nothing else.
pub fn section(
    report: &mut Report,
    root: Option<&Path>,
    clutter_dir: Option<&Path>,
    bundle: &Bundle,
    sim: (&Evaluation, &Evaluation),
    seed: u64,
    progress: &dyn Progress,
) -> Result<()> {
    report.section("Real data");
    let Some(objects) = root.map(|r| r.join("objects")).filter(|o| o.is_dir()) else {
        report.paragraph(
            "No real object views were found (data/real, here or in the source tree; `--real \
             DIR` names it): none was classified.",
        );
        if let Some(dir) = clutter_dir {
            clutter(report, bundle, dir)?;
        }
        return Ok(());
    };
    let root = objects.parent().unwrap_or(&objects).to_path_buf();
    report.paragraph(&format!(
        "Everything above is measured in gpsort's simulator. Here the same model meets real \
         sensors: the labelled object views of {objects} (in the repository's data/real: \
         RealSense-class RGB-D frames with object masks, iCub partial views, PCL's Kinect \
         milk carton; its README.md names every file and source) and the real scenes of \
         {scenes}. Nothing here was used to train or tune anything. Real rates are means over \
         instances (each object counts once), with 95% intervals by cluster bootstrap over \
         instances; with this few objects they are wide. Objects of the category \"other\" are \
         of none of the classes and should be called unknown.",
        objects = objects.display(),
        scenes = root.join("scenes").display(),
    ));
    let gp = recognise(
        &objects, None, bundle, &bundle.gp, RESAMPLES, seed, progress,
    )?;
    let svm = recognise(
        &objects,
        None,
        bundle,
        &bundle.svm,
        RESAMPLES,
        seed,
        progress,
    )?;
    comparison_table(report, &objects, sim, (&gp.card, &svm.card), seed)?;
    instance_table(report, bundle.classes(), &gp, &svm)?;
    object_pictures(report, &objects, bundle.classes(), &gp)?;
    scenes(report, bundle, &root.join("scenes"))?;
    if let Some(dir) = clutter_dir {
        clutter(report, bundle, dir)?;
    }
    Ok(())
}

/// Simulated and real numbers side by side, each row saying what it was measured on.
fn comparison_table(
    report: &mut Report,
    objects: &Path,
    sim: (&Evaluation, &Evaluation),
    real: (&Scorecard, &Scorecard),
    seed: u64,
) -> Result<()> {
    let mut t = Table::new(
        "real-vs-sim",
        "Recognition in simulation and on real objects (95% intervals)",
        &[
            "classifier",
            "simulated: unseen instances, per view (Wilson)",
            "real: in-class right, per instance (cluster bootstrap)",
            "real: most probable class right, novelty ignored",
            "real: in-class called unknown",
            "real: out-of-class called unknown",
            "real: novelty AUROC, out-of-class against in-class (any threshold)",
            "real: objects (in-class + out-of-class)",
        ],
    );
    for (name, s, r) in [("GP", sim.0, real.0), ("SVM", sim.1, real.1)] {
        let out = r.out_of_class.as_ref();
        t.row(&[
            name.to_string(),
            format!("{} of {} views", percent(&s.accuracy).trim(), s.views.len()),
            percent(&r.in_class.accuracy).trim().to_string(),
            percent(&r.in_class.top_class_accuracy).trim().to_string(),
            percent(&r.in_class.unknown_rate).trim().to_string(),
            out.map_or("—".into(), |o| {
                percent(&o.called_unknown).trim().to_string()
            }),
            r.novelty_trade
                .as_ref()
                .map_or("—".into(), |t| t.auroc.to_string()),
            format!(
                "{} + {}",
                r.in_class.instances,
                out.map_or(0, |o| o.instances)
            ),
        ]);
    }
    report.table(t)?;
    report.paragraph(&format!(
        "Simulated: the demo's test views (instances held out of training, each view taken \
         by a simulated sensor drawn for it: Kinect-, stereo- or ToF-like, 0.45–2 m away). \
         Real: {}, one view per object. The AUROC is the chance that an out-of-class \
         object is more novel than an in-class one, instances weighing the same (the \
         simulated held-out AUROC is in the novelty section). Bootstrap seed {seed}, \
         {RESAMPLES} resamples.",
        objects.display()
    ));
    Ok(())
}

/// What a view was called, with the probability of its most probable class.
fn called(v: &ViewOutcome, classes: &[String]) -> String {
    let name = v.called(classes);
    if name == UNKNOWN {
        format!("unknown ({} {:.2})", classes[v.top], v.probability)
    } else {
        format!("{name} {:.2}", v.probability)
    }
}

fn instance_table(
    report: &mut Report,
    classes: &[String],
    gp: &Recognised,
    svm: &Recognised,
) -> Result<()> {
    let mut t = Table::new(
        "real-objects",
        "Each real object view: its category and what each classifier called it",
        &["object", "view", "category", "GP", "SVM", "GP right"],
    );
    for v in &gp.views {
        let s = svm
            .views
            .iter()
            .find(|s| s.instance == v.instance && s.view == v.view);
        t.row(&[
            v.instance.clone(),
            v.view.clone(),
            if v.truth.is_some() {
                v.category.clone()
            } else {
                format!("{} (out-of-class)", v.category)
            },
            called(v, classes),
            s.map_or("—".into(), |s| called(s, classes)),
            match v.truth {
                Some(_) if v.right() => "yes".into(),
                Some(_) => "no".into(),
                None if v.unknown => "yes (unknown)".into(),
                None => "no (given a class)".into(),
            },
        ]);
    }
    for p in &gp.problems {
        t.row(&[
            p.path.display().to_string(),
            String::new(),
            String::new(),
            format!("not classified: {}", p.why),
            String::new(),
            String::new(),
        ]);
    }
    report.table(t)?;
    Ok(())
}

/// A small camera for pictures of one object cloud.
fn object_camera(cloud: &gpsort_cloud::Cloud, up: [f32; 3]) -> Result<Camera> {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut sum = [0f32; 3];
    let mut n = 0f32;
    for (_, p) in cloud.valid_points() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
            sum[k] += p[k];
        }
        n += 1.0;
    }
    // Seen from the sensor that took it (the cloud's viewpoint, the origin for most files).
    let eye = cloud.viewpoint().origin;
    let view = std::array::from_fn(|k| sum[k] / n.max(1.0) - eye[k]);
    Ok(Camera::framing(
        (lo, hi),
        view,
        up,
        Intrinsics::kinect().scaled(0.5),
    )?)
}

/// One picture per real object view: the frame it was cut from with the object coloured by
/// the GP's class, or the object cloud alone seen from its sensor.
fn object_pictures(
    report: &mut Report,
    objects: &Path,
    classes: &[String],
    gp: &Recognised,
) -> Result<()> {
    let palette = ClassPalette::new(classes);
    let listing = labelled::list(objects)?;
    for v in &gp.views {
        let Some(lv) = listing
            .views
            .iter()
            .find(|l| l.instance == v.instance && l.name == v.view)
        else {
            continue;
        };
        let (img, what) = picture(lv, v, classes, &palette).map_err(|e| {
            ReportError::step(format!("picture of {}", lv.source.path().display()), e)
        })?;
        let id = format!("real-{}-{}", v.instance.replace(['/', '.'], "-"), v.view);
        report.figure(
            &id,
            &img,
            &format!("{} ({}) classified by the GP", v.instance, v.category),
            &format!(
                "{}: {what}; GP: {}.",
                lv.source.path().display(),
                called(v, classes)
            ),
        )?;
    }
    Ok(())
}

fn picture(
    lv: &LabelledView,
    v: &ViewOutcome,
    classes: &[String],
    palette: &ClassPalette,
) -> Result<(gpsort_show::Image, &'static str)> {
    let object = labelled::load(lv).map_err(|e| ReportError::step("reading the view", e))?;
    let label = if v.unknown {
        Label::Unknown
    } else {
        Label::Class {
            index: v.top,
            confidence: Some(v.probability as f32),
        }
    };
    let text = called(v, classes);
    match (&lv.source, &object.pixels) {
        (ViewSource::Scene { depth, .. }, Some(pixels)) => {
            let dir = depth.parent().unwrap_or(Path::new("."));
            let (frame, _) = gpsort_compose::views::load_frame_stem(dir, &lv.name)
                .map_err(|e| ReportError::step("reading the view's frame", e))?
                .ok_or_else(|| {
                    ReportError::step("reading the view's frame", "its depth image went missing")
                })?;
            let views = [ObjectView {
                points: pixels,
                label,
                text,
            }];
            let img = gpsort_show::semantic_picture(
                &frame.cloud,
                &[],
                &views,
                palette,
                View::Sensor(OrganizedStyle::default()),
                11.0,
            )?;
            Ok((img, "the RGB-D frame, the masked object coloured by class"))
        }
        _ => {
            let all: Vec<u32> = (0..object.cloud.len() as u32).collect();
            let views = [ObjectView {
                points: &all,
                label,
                text,
            }];
            let camera = object_camera(&object.cloud, object.table.normal)?;
            let img = gpsort_show::semantic_picture(
                &object.cloud,
                &[],
                &views,
                palette,
                View::Camera(&camera, SplatStyle::default()),
                11.0,
            )?;
            Ok((img, "the segmented object cloud seen from its sensor"))
        }
    }
}

/// The real scenes: segmented and classified as `gpsort classify` does; no labels, so each
/// segment's class is shown, not scored.
fn scenes(report: &mut Report, bundle: &Bundle, dir: &Path) -> Result<()> {
    report.subsection("Real scenes (unlabelled)");
    let files = scene_files(dir);
    if files.is_empty() {
        report.paragraph(&format!("No scenes in {}.", dir.display()));
        return Ok(());
    }
    report.paragraph(
        "Whole real table tops, segmented and classified by the GP as `gpsort classify` does. \
         They carry no labels: read the pictures. Segments smaller than the pipeline's minimum \
         are not classified.",
    );
    let classes = bundle.classes();
    let palette = ClassPalette::new(classes);
    let describer = bundle.describer();
    let perception = study::pipeline(&describer, &bundle.gp);
    let mut t = Table::new(
        "real-scenes",
        "Real scenes: the objects found and what the GP called them",
        &["scene", "objects", "classes (probability)"],
    );
    for (k, path) in files.iter().enumerate() {
        let name = path
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().to_string());
        // The reader of `gpsort classify`: a cloud whose camera looks along −z (PCL's milk
        // scene) or one in a z-up frame is moved into the camera frame first.
        let outcome = SceneOptions::default()
            .load(path)
            .map_err(|e| e.to_string())
            .and_then(|scene| {
                let (seg, dets) = perception
                    .detect(&scene.camera)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Ok((scene.camera, seg, dets))
            });
        let (cloud, seg, dets) = match outcome {
            Ok((c, Some(s), d)) => (c, s, d),
            Ok((_, None, _)) => {
                t.row(&[name, "0".into(), "no valid point".into()]);
                continue;
            }
            Err(e) => {
                t.row(&[name, "—".into(), format!("failed: {e}")]);
                continue;
            }
        };
        let objects = crate::pictures::object_views(&dets, classes);
        let list: Vec<String> = objects.iter().map(|o| o.text.clone()).collect();
        t.row(&[name.clone(), dets.len().to_string(), list.join(", ")]);
        scene_figure(
            report,
            &format!("real-scene-{k}"),
            path,
            (&cloud, &seg, &objects),
            &palette,
        )?;
    }
    report.table(t)?;
    Ok(())
}

/// The point-cloud scenes (`.pcd`, `.ply`) of `dir`, sorted; none if it cannot be read.
fn scene_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("pcd") || e.eq_ignore_ascii_case("ply"))
            })
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    files
}

/// A figure of a segmented, classified scene seen from its sensor (organized clouds only).
fn scene_figure(
    report: &mut Report,
    id: &str,
    path: &Path,
    (cloud, seg, objects): (&Cloud, &Segmentation, &[ObjectView]),
    palette: &ClassPalette,
) -> Result<()> {
    if !cloud.is_organized() {
        return Ok(());
    }
    let img = gpsort_show::semantic_picture(
        cloud,
        &seg.table_indices(),
        objects,
        palette,
        View::Sensor(OrganizedStyle::default()),
        13.0,
    )?;
    let name = path
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().to_string());
    report.figure(
        id,
        &img,
        &format!("real scene {name} coloured by class"),
        &format!(
            "{}: the sensor's view, the table in grey and each segment coloured by the GP's \
             most probable class (lighter = less sure).",
            path.display()
        ),
    )?;
    Ok(())
}

/// Real table tops whose objects have categories (`<dir>/*.pcd` with mOSD labels and
/// `<dir>/categories.tsv`): each labelled object judged by what the GP called its whole
/// segment, as `gpsort eval segmentation --categories` judges it.
fn clutter(report: &mut Report, bundle: &Bundle, dir: &Path) -> Result<()> {
    report.subsection("Real cluttered scenes, labelled");
    let file = dir.join("categories.tsv");
    let categories = match TrueCategories::read(&file) {
        Ok(c) => c,
        Err(e) => {
            report.paragraph(&format!("No labelled scenes: {e}."));
            return Ok(());
        }
    };
    let files: Vec<PathBuf> = scene_files(dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| categories.of_scene(&n.to_string_lossy()))
                .is_some()
        })
        .collect();
    if files.is_empty() {
        report.paragraph(&format!(
            "No scene of {} is listed in {}.",
            dir.display(),
            file.display()
        ));
        return Ok(());
    }
    report.paragraph(&format!(
        "{n} real table tops with per-point object labels ({dir}; the repository's are Kinect \
         scenes of the mOSD database), whose objects have a category ({file}; the \
         repository's README says how they were labelled): segmented and classified by the GP \
         as `gpsort classify` does a cloud in the camera frame, each object judged by the \
         segment that is mostly of it and holds the most of it. An object of a class should \
         be called it; any other (tins, tubs) unknown. `gpsort eval segmentation DIR --model \
         MODEL --categories FILE` does the same for any labelled directory, such as all 23 \
         mOSD learn scenes.",
        n = files.len(),
        dir = dir.display(),
        file = file.display(),
    ));
    let classes = bundle.classes();
    let palette = ClassPalette::new(classes);
    let describer = bundle.describer();
    let perception = study::pipeline(&describer, &bundle.gp);
    let mut t = Table::new(
        "real-clutter",
        "Real cluttered scenes: each labelled object and what the GP called it",
        &["scene", "object", "category", "called", "novelty", "right"],
    );
    let mut total = Recognition::default();
    let mut skipped = Vec::new();
    for (k, path) in files.iter().enumerate() {
        let name = path
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().to_string());
        let cloud = match gpsort_cloud::io::read(path) {
            Ok(c) => c,
            Err(e) => {
                skipped.push(format!("{name}: {e}"));
                continue;
            }
        };
        let Some(truth) = cloud.labels() else {
            skipped.push(format!("{name}: no label field"));
            continue;
        };
        let (seg, dets) = match perception.detect(&cloud) {
            Ok((Some(seg), dets)) => (seg, dets),
            Ok((None, _)) => {
                skipped.push(format!("{name}: no valid point"));
                continue;
            }
            Err(e) => {
                skipped.push(format!("{name}: {e}"));
                continue;
            }
        };
        let Some(labels) = categories.labels_of(&name, truth, mosd_truth) else {
            continue;
        };
        let (r, calls) = pieces::recognise(truth, mosd_truth, &dets, &labels.categories, classes);
        total.merge(&r);
        for c in &calls {
            // Unknown says why in the novelty column, and what it is most like here.
            let called = c.in_words();
            t.row(&[
                name.clone(),
                c.object.to_string(),
                c.category.clone(),
                called,
                c.novelty.map_or("—".into(), |n| format!("{n:.2}")),
                if c.right { "yes" } else { "no" }.to_string(),
            ]);
        }
        let objects = crate::pictures::object_views(&dets, classes);
        scene_figure(
            report,
            &format!("real-clutter-{k}"),
            path,
            (&cloud, &seg, &objects),
            &palette,
        )?;
    }
    if !skipped.is_empty() {
        report.paragraph(&format!("Not judged: {}.", skipped.join("; ")));
    }
    if t.rows.is_empty() {
        return Ok(());
    }
    report.table(t)?;
    let (i, o) = (&total.in_class, &total.out_of_class);
    report.paragraph(&format!(
        "In-class objects right: {} of {} ({} called unknown, {} another class, {} in no \
         segment of their own or in a fragment); out-of-class objects called unknown: {} of \
         {}. Real, but {} scenes: read them as examples, not as rates.",
        i.right,
        i.objects,
        i.unknown,
        i.wrong,
        i.missed,
        o.unknown,
        o.objects,
        files.len() - skipped.len()
    ));
    Ok(())
}
