//! Real input to `gpsort info`, `segment` and `classify` (issue 17, items 1, 2, 8, 10): depth
//! PNGs with intrinsics and colour, a cloud whose camera looks along −z, a z-up robot-frame
//! object, one segmented object with and without `--up`, the label image against the JSON,
//! and one clear error per kind of bad input, naming the file and the problem.

mod common;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/real")
        .join(rel)
}

fn gpsort() -> Command {
    Command::cargo_bin("gpsort").unwrap()
}

fn run(cmd: &mut Command) -> (bool, String, String) {
    let o = cmd.output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

fn json_ok(cmd: &mut Command) -> Value {
    let (ok, out, err) = run(cmd);
    assert!(ok, "failed: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// The error of a command that must fail.
fn fails(cmd: &mut Command) -> String {
    let (ok, out, err) = run(cmd);
    assert!(!ok, "should have failed; stdout {out}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

const MUG: &str = "objects/mug/blue_mug/view0";

fn mug(suffix: &str) -> PathBuf {
    data(&format!("{MUG}-{suffix}"))
}

/// Raw 16-bit values of a PNG.
fn png_u16(path: &Path) -> (usize, usize, Vec<u16>) {
    let bytes = std::fs::read(path).unwrap();
    gpsort_cloud::io::depth_png::decode(&bytes, path).unwrap()
}

#[test]
fn info_reads_a_depth_png_with_its_intrinsics() {
    let v = json_ok(
        gpsort()
            .arg("info")
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(mug("intrinsics.json"))
            .arg("--json"),
    );
    let r = &v[0];
    assert_eq!(r["format"], "PNG");
    assert_eq!(
        (r["width"].as_u64(), r["height"].as_u64()),
        (Some(640), Some(480))
    );
    let (_, _, depth) = png_u16(&mug("depth.png"));
    let nonzero = depth.iter().filter(|&&d| d != 0).count() as u64;
    assert_eq!(r["valid"].as_u64(), Some(nonzero));
    assert_eq!(r["frame"], "camera");
    // Millimetres → metres: the deepest valid z is the largest raw value / 1000.
    let zmax = f64::from(*depth.iter().max().unwrap()) / 1000.0;
    let got = r["bounds"]["max"][2].as_f64().unwrap();
    assert!((got - zmax).abs() < 1e-4, "{got} vs {zmax}");
    // Text intrinsics with another depth scale halve every depth.
    let v = json_ok(gpsort().arg("info").arg(mug("depth.png")).args([
        "--intrinsics",
        "616.37,616.2,310.26,236.6",
        "--depth-scale",
        "2000",
        "--json",
    ]));
    let got = v[0]["bounds"]["max"][2].as_f64().unwrap();
    assert!((got - zmax / 2.0).abs() < 1e-4, "{got} vs {}", zmax / 2.0);
}

#[test]
fn segment_a_depth_png_and_a_minus_z_scene_in_their_own_frames() {
    let dir = tempfile::tempdir().unwrap();
    let labels = dir.path().join("labels.pcd");
    let v = json_ok(
        gpsort()
            .arg("segment")
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(mug("intrinsics.json"))
            .arg("--json")
            .arg("--out")
            .arg(&labels),
    );
    assert_eq!(v["frame"], "camera");
    assert!(!v["objects"].as_array().unwrap().is_empty(), "{v}");
    let l = gpsort_cloud::io::read(&labels).unwrap();
    assert_eq!((l.width(), l.height()), (640, 480));
    // PCL's milk scene: the camera looks along −z. Detected, segmented, reported in its frame.
    let milk = data("scenes/milk_cartoon_all_small_clorox.pcd");
    let v = json_ok(gpsort().arg("segment").arg(&milk).arg("--json"));
    assert_eq!(v["frame"], "camera-gl");
    let objects = v["objects"].as_array().unwrap();
    assert!(objects.len() >= 2, "{v}");
    for o in objects {
        assert!(o["centroid"][2].as_f64().unwrap() < 0.0, "{o}");
    }
    // The table's normal points at the sensor: +z in a camera looking along −z.
    assert!(v["plane"][2].as_f64().unwrap() > 0.5, "{}", v["plane"]);
    // Taken as a +z camera, nothing is in range, and the error says what to try.
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(&milk)
            .args(["--frame", "camera"]),
    );
    assert!(
        e.contains("milk_cartoon_all_small_clorox.pcd") && e.contains("--frame camera-gl"),
        "{e}"
    );
}

/// PCL's milk scene written in millimetres: with `--units mm` it segments as the metre file
/// does, centroids in metres; without, the error names the file and suggests the flag.
#[test]
fn segment_a_scene_stored_in_millimetres() {
    let milk = data("scenes/milk_cartoon_all_small_clorox.pcd");
    let mut cloud = gpsort_cloud::io::read(&milk).unwrap();
    cloud.scale_coordinates(1000.0);
    let dir = tempfile::tempdir().unwrap();
    let mm = dir.path().join("milk_mm.pcd");
    gpsort_cloud::io::write(&mm, &cloud).unwrap();
    let metres = json_ok(gpsort().arg("segment").arg(&milk).arg("--json"));
    let scaled = json_ok(
        gpsort()
            .arg("segment")
            .arg(&mm)
            .args(["--units", "mm", "--json"]),
    );
    let (a, b) = (
        metres["objects"].as_array().unwrap(),
        scaled["objects"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len(), "{metres} {scaled}");
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x["points"], y["points"]);
        for k in 0..3 {
            let (p, q) = (
                x["centroid"][k].as_f64().unwrap(),
                y["centroid"][k].as_f64().unwrap(),
            );
            assert!((p - q).abs() < 1e-4, "{x} {y}");
        }
    }
    let e = fails(gpsort().arg("segment").arg(&mm));
    assert!(e.contains("milk_mm.pcd") && e.contains("--units mm"), "{e}");
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(mug("depth.png"))
            .args(["--units", "mm"]),
    );
    assert!(
        e.contains("view0-depth.png") && e.contains("--depth-scale"),
        "{e}"
    );
}

#[test]
fn classify_writes_nothing_beside_its_input_without_out() {
    // A scene in a directory of its own, as in a dataset: classified, printed, left alone.
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.pcd");
    std::fs::copy(data("scenes/table_scene_mug_stereo_textured.pcd"), &scene).unwrap();
    let (ok, out, err) = run(gpsort()
        .arg("classify")
        .arg(&scene)
        .arg("--model")
        .arg(common::model()));
    assert!(ok, "{err}");
    assert!(
        out.contains("1 objects") || out.contains("objects"),
        "{out}"
    );
    assert!(
        err.contains("no files written") && err.contains("--out"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["scene.pcd"]);
}

#[test]
fn classify_a_depth_png_writes_labels_matching_the_json() {
    let dir = tempfile::tempdir().unwrap();
    // Into a directory that does not exist yet: classify makes it.
    let prefix = dir.path().join("new/dir/mug");
    let v = json_ok(
        gpsort()
            .arg("classify")
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(mug("intrinsics.json"))
            .arg("--rgb")
            .arg(mug("color.png"))
            .arg("--model")
            .arg(common::model())
            .arg("--json")
            .arg("--out")
            .arg(&prefix),
    );
    let objects = v.as_array().unwrap();
    assert!(!objects.is_empty());
    let (w, h, ids) = png_u16(&dir.path().join("new/dir/mug.labels.png"));
    assert_eq!((w, h), (640, 480));
    for o in objects {
        let id = o["id"].as_u64().unwrap() as u16;
        let count = ids.iter().filter(|&&v| v == id).count() as u64;
        assert_eq!(Some(count), o["points"].as_u64(), "object {id}");
        for key in [
            "class",
            "probability",
            "probabilities",
            "novelty",
            "centroid",
        ] {
            assert!(o.get(key).is_some(), "no {key} in {o}");
        }
        // "unknown" is exactly the objects whose novelty is above the threshold (1); a
        // fragment (no code, no novelty) is never given a class.
        let novelty = o["novelty"].as_f64();
        let unknown = o["class"] == "unknown";
        let described = o["described"].as_bool().unwrap();
        assert_eq!(described, novelty.is_some(), "{o}");
        assert_eq!(unknown, novelty.is_none_or(|n| n > 1.0), "{o}");
    }
    let max_id = objects.len() as u16;
    assert!(ids.iter().all(|&v| v <= max_id));
    // The mug's pixels (its mask) are mostly one object's.
    let (mw, _, mask) = {
        let (w, h, m) = gpsort_cloud::io::rgbd::read_mask(&mug("mask.png")).unwrap();
        (w, h, m)
    };
    assert_eq!(mw, 640);
    let on_mug: Vec<u16> = ids
        .iter()
        .zip(&mask)
        .filter(|(_, m)| **m)
        .map(|(v, _)| *v)
        .collect();
    let best = (1..=max_id)
        .map(|id| on_mug.iter().filter(|&&v| v == id).count())
        .max()
        .unwrap();
    assert!(best * 2 > on_mug.len(), "{best} of {}", on_mug.len());
}

#[test]
fn classify_one_segmented_object_with_and_without_up() {
    let model = common::model();
    let boxview = data("objects/juice_box/icub_box/view0.pcd");
    let cloud = gpsort_cloud::io::read(&boxview).unwrap();
    let n = cloud.valid_count();
    let mean: Vec<f64> = (0..3)
        .map(|k| {
            cloud
                .valid_points()
                .map(|(_, p)| f64::from(p[k]))
                .sum::<f64>()
                / n as f64
        })
        .collect();
    // A z-up robot frame: the flag gives the up direction.
    let v = json_ok(
        gpsort()
            .args([
                "classify", "--object", "--frame", "z-up", "--json", "--model",
            ])
            .arg(model)
            .arg(&boxview),
    );
    let objects = v.as_array().unwrap();
    assert_eq!(objects.len(), 1);
    let o = &objects[0];
    assert_eq!(o["id"], 1);
    assert_eq!(o["points"].as_u64(), Some(n as u64));
    for k in 0..3 {
        let c = o["centroid"][k].as_f64().unwrap();
        assert!((c - mean[k]).abs() < 1e-4, "{c} vs {}", mean[k]);
    }
    let p: f64 = o["probabilities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e[1].as_f64().unwrap())
        .sum();
    assert!((p - 1.0).abs() < 1e-6);
    // The same up given explicitly is the same answer.
    let given = json_ok(
        gpsort()
            .args(["classify", "--object", "--up", "0,0,1", "--json", "--model"])
            .arg(model)
            .arg(&boxview),
    );
    assert_eq!(given, v);
    // A robot frame without either: the error says what to give.
    let e = fails(
        gpsort()
            .args(["classify", "--object", "--model"])
            .arg(model)
            .arg(&boxview),
    );
    assert!(
        e.contains("view0.pcd") && e.contains("--frame") && e.contains("--up"),
        "{e}"
    );
    // PCL's milk carton (camera looking along −z): up estimated, reported, classified.
    let milk = data("objects/milk_carton/pcl_milk/view0.pcd");
    let (ok, out, err) = run(gpsort()
        .args(["classify", "--object", "--json", "--model"])
        .arg(model)
        .arg(&milk));
    assert!(ok, "{err}");
    assert!(err.contains("up (") && err.contains("Normals"), "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 1);
    assert!(v[0]["centroid"][2].as_f64().unwrap() < 0.0);
}

/// The top probability and the novelty of a JSON object (`classify`'s or a view of `eval
/// recognition`'s).
fn probabilities(o: &Value) -> Vec<f64> {
    ["probability", "novelty"]
        .iter()
        .map(|k| o[k].as_f64().unwrap_or_else(|| panic!("no {k} in {o}")))
        .collect()
}

#[test]
fn eval_takes_the_up_of_object_clouds_from_frame_json_or_the_flag() {
    let model = common::model();
    let t = tempfile::tempdir().unwrap();
    let src = data("objects/juice_box/icub_box");
    let cloud = src.join("view0.pcd");
    assert!(
        src.join("frame.json").is_file(),
        "data/real keeps the iCub frames"
    );
    // One copy says its frame (z up, as the robot's root frame is); one does not.
    for (dir, frame) in [("juice_box/said", true), ("juice_box/unsaid", false)] {
        let d = t.path().join(dir);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::copy(&cloud, d.join("view0.pcd")).unwrap();
        if frame {
            std::fs::copy(src.join("frame.json"), d.join("frame.json")).unwrap();
        }
    }
    let classify = json_ok(
        gpsort()
            .args(["classify", "--object", "--up", "0,0,1", "--json", "--model"])
            .arg(model)
            .arg(&cloud),
    );
    let given = probabilities(&classify[0]);
    let eval = |up: Option<&str>| {
        let mut c = gpsort();
        c.args(["eval", "recognition", "--json", "--model"])
            .arg(model)
            .arg(t.path());
        if let Some(up) = up {
            c.args(["--up", up]);
        }
        let v = json_ok(&mut c);
        let views = v["views"].as_array().unwrap().clone();
        assert_eq!(views.len(), 2, "{v}");
        views
    };
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    let estimated = eval(None);
    assert_eq!(estimated[0]["instance"], "juice_box/said");
    assert!(
        close(&probabilities(&estimated[0]), &given),
        "frame.json gives what classify --up gives: {} vs {given:?}",
        estimated[0]
    );
    let flagged = eval(Some("0,0,1"));
    assert!(
        close(&probabilities(&flagged[1]), &given),
        "--up gives the same to the cloud without frame.json: {}",
        flagged[1]
    );
    // The estimate is another up than z for this robot-frame cloud, so it is another answer:
    // the up given was used, not ignored.
    assert!(
        !close(&probabilities(&estimated[1]), &given),
        "{}",
        estimated[1]
    );
    // A frame.json that is not one is named, and its views skipped.
    std::fs::write(
        t.path().join("juice_box/said/frame.json"),
        "{\"up\": \"z\"}",
    )
    .unwrap();
    let (ok, out, err) = run(gpsort()
        .args(["eval", "recognition", "--json", "--model"])
        .arg(model)
        .arg(t.path()));
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["views"].as_array().unwrap().len(), 1);
    let skipped = v["skipped"].to_string();
    assert!(
        skipped.contains("said/frame.json") && skipped.contains("skipped"),
        "{skipped}"
    );
}

#[test]
fn eval_segmentation_with_a_model_counts_what_classify_calls_each_segment() {
    let model = common::model();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd");
    let v = json_ok(
        gpsort()
            .args(["eval", "segmentation", "--json", "--model"])
            .arg(model)
            .arg(&dir),
    );
    let c = &v["classified"];
    let scenes = c["scenes"].as_array().unwrap();
    // data/mosd/README.md: learn33 holds 5 objects, learn39 4.
    let truth: Vec<(&str, u64)> = scenes
        .iter()
        .map(|s| {
            (
                s["scene"].as_str().unwrap(),
                s["true_objects"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(truth, [("learn33.pcd", 5), ("learn39.pcd", 4)]);
    for s in scenes {
        let objects = json_ok(
            gpsort()
                .args(["classify", "--json", "--model"])
                .arg(model)
                .arg(dir.join(s["scene"].as_str().unwrap())),
        );
        let objects = objects.as_array().unwrap();
        let sum = |called: &str| -> u64 {
            ["whole", "pieces", "background"]
                .iter()
                .map(|kind| s[kind][called].as_u64().unwrap())
                .sum()
        };
        // Every segment classify reports is counted once, as classify calls it.
        let n = objects.len() as u64;
        assert_eq!(sum("class") + sum("unknown") + sum("fragment"), n, "{s}");
        let with_class = objects.iter().filter(|o| o["class"] != "unknown").count();
        let fragments = objects.iter().filter(|o| o["described"] == false).count();
        assert_eq!(sum("class"), with_class as u64, "{s}");
        assert_eq!(sum("fragment"), fragments as u64, "{s}");
        // At most one whole detection per true object.
        let whole = ["class", "unknown", "fragment"]
            .iter()
            .map(|k| s["whole"][k].as_u64().unwrap())
            .sum::<u64>();
        assert!(whole <= s["true_objects"].as_u64().unwrap(), "{s}");
    }
    assert_eq!(c["total"]["scenes"], 2);
    assert_eq!(c["total"]["true_objects"], 9);
}

#[test]
fn eval_segmentation_judges_each_labelled_object_by_its_category() {
    let model = common::model();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd");
    let cats = root.join("categories.tsv");
    let v = json_ok(
        gpsort()
            .args(["eval", "segmentation", "--json", "--model"])
            .arg(model)
            .arg("--categories")
            .arg(&cats)
            .arg(&root),
    );
    let c = &v["classified"];
    // data/mosd/categories.tsv: learn33 holds a bowl, two mugs, a tin and a tub; learn39 two
    // mugs, a tin and a tub.
    let r = &c["recognition"];
    assert_eq!(r["in_class"]["objects"], 5, "{r}");
    assert_eq!(r["out_of_class"]["objects"], 4, "{r}");
    let mut tallied = (0, 0, 0, 0);
    for s in c["scenes"].as_array().unwrap() {
        let calls = s["objects"].as_array().unwrap();
        let ids: Vec<u64> = calls
            .iter()
            .map(|o| o["object"].as_u64().unwrap())
            .collect();
        let want: &[u64] = if s["scene"] == "learn33.pcd" {
            &[2, 3, 4, 5, 6]
        } else {
            &[2, 3, 4, 5]
        };
        assert_eq!(ids, want, "{s}");
        // What each whole object was called is what classify says of one of its segments.
        let classified = json_ok(
            gpsort()
                .args(["classify", "--json", "--model"])
                .arg(model)
                .arg(root.join(s["scene"].as_str().unwrap())),
        );
        let mut said: Vec<String> = classified
            .as_array()
            .unwrap()
            .iter()
            .map(|o| o["class"].as_str().unwrap().to_string())
            .collect();
        for o in calls {
            let called = o["called"].as_str().unwrap();
            let category = o["category"].as_str().unwrap();
            let in_class =
                ["bottle", "milk_carton", "bowl", "mug", "juice_box"].contains(&category);
            if !matches!(called, "missed" | "fragment") {
                let k = said.iter().position(|c| c == called);
                assert!(k.is_some(), "{called} is not among classify's {said:?}");
                said.remove(k.unwrap());
            }
            let right = if in_class {
                called == category
            } else {
                called == "unknown"
            };
            assert_eq!(o["right"], right, "{o}");
            match (in_class, called) {
                (true, c) if c == category => tallied.0 += 1,
                (true, "unknown") => tallied.1 += 1,
                (false, "unknown") => tallied.2 += 1,
                (false, "missed" | "fragment") => {}
                (false, _) => tallied.3 += 1,
                _ => {}
            }
        }
    }
    let n = |k: &str, f: &str| r[k][f].as_u64().unwrap();
    assert_eq!(
        tallied,
        (
            n("in_class", "right"),
            n("in_class", "unknown"),
            n("out_of_class", "unknown"),
            n("out_of_class", "wrong")
        )
    );
    // The novelty AUROC over the described objects, each one sample: the share of
    // (out-of-class, in-class) pairs where the out-of-class object is the more novel.
    let (mut inn, mut out) = (Vec::new(), Vec::new());
    for s in c["scenes"].as_array().unwrap() {
        for o in s["objects"].as_array().unwrap() {
            if let Some(nv) = o["novelty"].as_f64() {
                let in_class = ["bottle", "milk_carton", "bowl", "mug", "juice_box"]
                    .contains(&o["category"].as_str().unwrap());
                if in_class { &mut inn } else { &mut out }.push(nv);
            }
        }
    }
    let pairs: f64 = out
        .iter()
        .flat_map(|o| inn.iter().map(move |i| (o, i)))
        .map(|(o, i)| {
            if o > i {
                1.0
            } else if o == i {
                0.5
            } else {
                0.0
            }
        })
        .sum();
    let t = &c["novelty_trade"];
    let auroc = t["auroc"]["mean"].as_f64().unwrap();
    assert!(
        (auroc - pairs / (inn.len() * out.len()) as f64).abs() < 1e-12,
        "{t}"
    );
    assert_eq!(t["in_class_instances"], inn.len());
    assert_eq!(t["out_of_class_instances"], out.len());

    // A scene the file does not list is named in a warning; a faulty file is refused with its
    // line.
    let dir = tempfile::tempdir().unwrap();
    let partial = dir.path().join("cats.tsv");
    // `eval segmentation` of data/mosd with these categories.
    let eval_with = |rows: &str| {
        std::fs::write(&partial, format!("scene\tobject\tcategory\n{rows}")).unwrap();
        let mut c = gpsort();
        c.args(["eval", "segmentation", "--model"])
            .arg(model)
            .arg("--categories")
            .arg(&partial)
            .arg(&root);
        c
    };
    let (ok, _, err) = run(&mut eval_with("learn33.pcd\t2\tother\n"));
    assert!(ok, "{err}");
    assert!(err.contains("no categories for learn39.pcd"), "{err}");
    assert!(
        err.contains("4 objects of learn33.pcd have no category"),
        "{err}"
    );
    let (ok, _, err) = run(&mut eval_with(
        "learn33.pcd\t5\tmugs\nlearn39.pcd\t2\tother\n",
    ));
    assert!(ok, "{err}");
    assert!(
        err.contains("cats.tsv: mugs not a class of the model"),
        "{err}"
    );
    let e = fails(&mut eval_with("learn33.pcd\tx\tother\n"));
    assert!(e.contains("cats.tsv, line 2: object id `x`"), "{e}");
}

#[test]
fn classify_prints_why_an_object_is_unknown_and_what_a_fragment_is() {
    let model = common::model();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd/learn33.pcd");
    let objects = json_ok(
        gpsort()
            .args(["classify", "--json", "--model"])
            .arg(model)
            .arg(&scene),
    );
    let (ok, text, err) = run(gpsort()
        .args(["classify", "--model"])
        .arg(model)
        .arg(&scene));
    assert!(ok, "{err}");
    for o in objects.as_array().unwrap() {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("#{} ", o["id"])))
            .unwrap_or_else(|| panic!("no line for object {}: {text}", o["id"]));
        if o["described"] == false {
            assert!(
                line.contains("fragment: too small or thin to describe"),
                "{line}"
            );
            continue;
        }
        let novelty = o["novelty"].as_f64().unwrap();
        let shown = [2, 3, 5].map(|d| format!("novelty {novelty:.d$}"));
        assert!(
            shown.iter().any(|s| line.contains(s)),
            "{line} vs {novelty}"
        );
        if o["class"] == "unknown" {
            assert!(
                novelty > 1.0 && line.contains("unknown: novelty") && line.contains("most like"),
                "{line}"
            );
        } else {
            let class = o["class"].as_str().unwrap();
            assert!(line.contains(&format!("{class} ")), "{line}");
        }
    }
}

#[test]
fn unknown_above_moves_the_threshold_every_novelty_figure_is_a_multiple_of() {
    let model = common::model();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd/learn33.pcd");
    let classify = |factor: &str| {
        json_ok(
            gpsort()
                .args(["classify", "--json", "--unknown-above", factor, "--model"])
                .arg(model)
                .arg(&scene),
        )
    };
    let described = |v: &Value| -> Vec<Value> {
        v.as_array()
            .unwrap()
            .iter()
            .filter(|o| o["described"] != false)
            .cloned()
            .collect()
    };
    let (base, lenient, strict) = (
        described(&classify("1")),
        described(&classify("1000")),
        described(&classify("0.001")),
    );
    assert!(!base.is_empty());
    assert_eq!((lenient.len(), strict.len()), (base.len(), base.len()));
    for ((b, l), s) in base.iter().zip(&lenient).zip(&strict) {
        let n = b["novelty"].as_f64().unwrap();
        assert!(
            (l["novelty"].as_f64().unwrap() - n / 1000.0).abs() < 1e-9,
            "{l} vs {b}"
        );
        assert!((s["novelty"].as_f64().unwrap() - n * 1000.0).abs() < 1e-6 * n * 1000.0);
        // Far above every novelty nothing is unknown; far below everything is.
        assert_ne!(l["class"], "unknown", "{l}");
        assert_eq!(s["class"], "unknown", "{s}");
        // The class probabilities do not move with the threshold.
        assert_eq!(l["probabilities"], b["probabilities"]);
    }
    for bad in ["0", "-1", "nan"] {
        let e = fails(
            gpsort()
                .args(["classify", "--unknown-above", bad, "--model"])
                .arg(model)
                .arg(&scene),
        );
        assert!(
            e.contains("--unknown-above") && e.contains("positive number"),
            "{bad}: {e}"
        );
    }
}

#[test]
fn bad_real_input_is_refused_naming_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let k = mug("intrinsics.json");
    let classify = || {
        let mut c = gpsort();
        c.arg("classify").arg("--model").arg(common::model());
        c
    };
    // An 8-bit image given as depth (the mask), and a colour image.
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(mug("mask.png"))
            .arg("--intrinsics")
            .arg(&k),
    );
    assert!(
        e.contains("view0-mask.png") && e.contains("16-bit") && e.contains("8-bit"),
        "{e}"
    );
    let e = fails(classify().arg(mug("color.png")).arg("--intrinsics").arg(&k));
    assert!(e.contains("view0-color.png") && e.contains("--rgb"), "{e}");
    // No intrinsics (no NAME-intrinsics.json beside it either).
    let lone = dir.path().join("frame.png");
    std::fs::copy(mug("depth.png"), &lone).unwrap();
    let e = fails(gpsort().arg("info").arg(&lone));
    assert!(e.contains("frame.png") && e.contains("--intrinsics"), "{e}");
    // Intrinsics of another image size.
    let small = dir.path().join("small.json");
    std::fs::write(
        &small,
        r#"{"fx": 308, "fy": 308, "cx": 155, "cy": 118, "width": 320, "height": 240}"#,
    )
    .unwrap();
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(&small),
    );
    assert!(
        e.contains("view0-depth.png") && e.contains("640x480") && e.contains("320x240"),
        "{e}"
    );
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(&lone)
            .args(["--intrinsics", "308,308,155,118"]),
    );
    assert!(
        e.contains("frame.png") && e.contains("principal point"),
        "{e}"
    );
    // A colour image of another size.
    let rgb = dir.path().join("rgb-small.png");
    {
        let f = std::fs::File::create(&rgb).unwrap();
        let mut enc = png::Encoder::new(f, 320, 240);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&vec![128u8; 320 * 240 * 3]).unwrap();
    }
    let e = fails(
        classify()
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(&k)
            .arg("--rgb")
            .arg(&rgb),
    );
    assert!(
        e.contains("rgb-small.png") && e.contains("320x240") && e.contains("640x480"),
        "{e}"
    );
    // A depth scale of zero.
    let e = fails(
        gpsort()
            .arg("segment")
            .arg(mug("depth.png"))
            .arg("--intrinsics")
            .arg(&k)
            .args(["--depth-scale", "0"]),
    );
    assert!(
        e.contains("view0-depth.png") && e.contains("depth scale 0"),
        "{e}"
    );
    // --object on a whole scene, and on a cloud with no valid point.
    let e = fails(
        classify()
            .arg("--object")
            .arg(data("scenes/table_scene_mug_stereo_textured.pcd")),
    );
    assert!(
        e.contains("table_scene_mug_stereo_textured.pcd") && e.contains("whole scene"),
        "{e}"
    );
    let empty = dir.path().join("empty.pcd");
    gpsort_cloud::io::write(
        &empty,
        &gpsort_cloud::Cloud::from_points(vec![[f32::NAN; 3]; 5]),
    )
    .unwrap();
    let e = fails(
        classify()
            .arg("--object")
            .arg("--up")
            .arg("0,0,1")
            .arg(&empty),
    );
    assert!(
        e.contains("empty.pcd") && e.contains("valid object points"),
        "{e}"
    );
}
