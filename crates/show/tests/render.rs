//! Rendering clouds, checked on decoded PNG pixels of a ray-cast table-top scene whose truth
//! is known per pixel.

mod common;

use common::scene::{self, Hit};
use common::{out_dir, through_png};
use gpsort_cloud::{Cloud, Rgba};
use gpsort_show::palette::{self, ClassPalette};
use gpsort_show::render::{grid_bounds, render_points_with_depth};
use gpsort_show::*;

/// Labels for the scene: each object by its true class, with made-up confidences.
fn labels(hits: &[Hit], palette: &ClassPalette) -> Vec<Label> {
    let objs = scene::objects();
    hits.iter()
        .map(|h| match h {
            Hit::Nothing => Label::Unlabelled,
            Hit::Table => Label::Table,
            Hit::Object(k) => Label::Class {
                index: palette.index_of(objs[*k].0).unwrap(),
                confidence: Some(if *k == 4 { 0.45 } else { 0.93 }),
            },
        })
        .collect()
}

fn object_indices(hits: &[Hit], k: usize) -> Vec<u32> {
    hits.iter()
        .enumerate()
        .filter(|(_, h)| **h == Hit::Object(k))
        .map(|(i, _)| i as u32)
        .collect()
}

#[test]
fn organized_render_shows_each_class_in_its_colour_where_it_is() {
    let dir = out_dir("render");
    let cam = scene::sensor(1.0);
    let (cloud, hits) = scene::capture(&cam);
    let p = ClassPalette::paper();
    let coloured =
        colour_by_class(&cloud, &labels(&hits, &p), &p, &SemanticStyle::default()).unwrap();
    let img = render_organized(&coloured, &OrganizedStyle::default()).unwrap();
    let img = through_png(&img, &dir, "organized.png");
    assert_eq!((img.width(), img.height()), (640, 480));
    let w = cloud.width();
    let mut checked = 0;
    for (i, h) in hits.iter().enumerate() {
        let got = img.pixel((i % w) as i64, (i / w) as i64).unwrap();
        let want = match h {
            Hit::Nothing => palette::BACKGROUND,
            Hit::Table => palette::TABLE,
            Hit::Object(4) => palette::shade(palette::BLUE, 0.45),
            Hit::Object(k) => {
                palette::shade(p.colour(p.index_of(scene::objects()[*k].0).unwrap()), 0.93)
            }
        };
        assert_eq!(got, want, "pixel {i} ({h:?})");
        checked += 1;
    }
    assert_eq!(checked, 640 * 480);
    // The mug really is yellow: red and green high, blue low.
    let mug = object_indices(&hits, 0);
    assert!(mug.len() > 500);
    let c = img
        .pixel(
            (mug[mug.len() / 2] as usize % w) as i64,
            (mug[mug.len() / 2] as usize / w) as i64,
        )
        .unwrap();
    assert!(c.r > 200 && c.g > 180 && c.b < 60, "{c:?}");
}

#[test]
fn splat_render_from_the_sensor_pose_matches_the_grid_and_a_red_point_lands_where_it_projects() {
    let dir = out_dir("render");
    let cam = scene::sensor(0.5);
    let (cloud, hits) = scene::capture(&cam);
    let p = ClassPalette::paper();
    let coloured =
        colour_by_class(&cloud, &labels(&hits, &p), &p, &SemanticStyle::default()).unwrap();
    let style = SplatStyle {
        point_size: PointSize::Pixels(1),
        depth_shading: false,
        ..SplatStyle::default()
    };
    let splat = render_points(&coloured, &cam, &style).unwrap();
    let grid = render_organized(&coloured, &OrganizedStyle::default()).unwrap();
    let same = splat
        .as_raw()
        .chunks(3)
        .zip(grid.as_raw().chunks(3))
        .filter(|(a, b)| a == b)
        .count();
    let n = (splat.width() * splat.height()) as usize;
    assert!(same as f64 > 0.995 * n as f64, "{same} of {n} pixels agree");

    // Seen from another place, the bottle (red) is where its points project.
    let other = Camera::new(
        Intrinsics::kinect(),
        Pose::look_at([0.7, -0.6, 0.6], [0.0, 0.0, 0.08], [0.0, 0.0, 1.0]).unwrap(),
    )
    .unwrap();
    let styled = SplatStyle {
        point_size: PointSize::Metres(0.006),
        ..SplatStyle::default()
    };
    let r = render_points_with_depth(&coloured, &other, &styled).unwrap();
    let img = through_png(&r.image, &dir, "splat_other_view.png");
    let bottle = object_indices(&hits, 1);
    let mut red_hits = 0;
    let mut visible = 0;
    for &i in bottle.iter().step_by(7) {
        let q = cloud.point(i as usize).unwrap();
        let (u, v, z) = other.project(q).unwrap();
        let (x, y) = (u.round() as i64, v.round() as i64);
        // Only points that won the z-buffer (not hidden behind something) must show.
        let d = r.depth[(y * 640 + x) as usize];
        if (d - z).abs() < 0.004 {
            visible += 1;
            let c = img.pixel(x, y).unwrap();
            if c.r > 120 && c.g < c.r / 2 && c.b < c.r / 2 {
                red_hits += 1;
            }
        }
    }
    assert!(visible > 30, "only {visible} bottle points visible");
    assert!(
        red_hits as f64 > 0.95 * visible as f64,
        "{red_hits} of {visible} red"
    );
}

#[test]
fn labels_on_a_render_have_text_inside_their_box() {
    let dir = out_dir("render");
    let cam = scene::sensor(1.0);
    let (cloud, hits) = scene::capture(&cam);
    let p = ClassPalette::paper();
    let coloured =
        colour_by_class(&cloud, &labels(&hits, &p), &p, &SemanticStyle::default()).unwrap();
    let mut img = render_organized(
        &coloured,
        &OrganizedStyle {
            depth_shading: true,
            ..Default::default()
        },
    )
    .unwrap();
    let objs = scene::objects();
    let notes: Vec<Annotation> = (0..objs.len())
        .map(|k| {
            let idx = p.index_of(objs[k].0).unwrap();
            let conf = if k == 4 { 0.45 } else { 0.93 };
            Annotation {
                rect: grid_bounds(&cloud, &object_indices(&hits, k)).unwrap(),
                text: format!("{} {conf:.2}", objs[k].0.replace('_', " ")),
                colour: p.colour(idx),
            }
        })
        .collect();
    let boxes = annotate(&mut img, &notes, 15.0);
    img.draw_arrow((80.0, 420.0), (200.0, 380.0), Rgba::rgb(0, 0, 0), 2);
    let img = through_png(&img, &dir, "annotated.png");
    for (b, a) in boxes.iter().zip(&notes) {
        assert!(b.width() > 40 && b.height() > 12, "{b:?}");
        let bg = a.colour;
        let text_colour = image::contrasting_text(bg);
        let mut ink = 0;
        for y in b.y0..b.y1 {
            for x in b.x0..b.x1 {
                let c = img.pixel(x, y).unwrap();
                if palette::distance(c, text_colour) < palette::distance(c, bg) {
                    ink += 1;
                }
            }
        }
        assert!(ink > 40, "label {:?} has {ink} text pixels", a.text);
        // The box outline is drawn in the class colour on the object's bounds.
        assert_eq!(img.pixel(a.rect.x0, a.rect.y1 - 1), Some(bg));
    }
}

#[test]
fn all_invalid_and_empty_clouds_render_blank() {
    let dir = out_dir("render");
    let bg = Rgba::rgb(250, 250, 250);
    let invalid = Cloud::organized(8, 6, vec![[f32::NAN; 3]; 48]);
    let img = render_organized(
        &invalid,
        &OrganizedStyle {
            background: bg,
            depth_shading: true,
            ..Default::default()
        },
    )
    .unwrap();
    let img = through_png(&img, &dir, "blank.png");
    assert!(img.as_raw().chunks(3).all(|p| p == [250, 250, 250]));
    let cam = scene::sensor(0.25);
    for cloud in [
        invalid,
        Cloud::from_points(vec![]),
        Cloud::from_points(vec![[0.0, 0.0, -5.0]]),
    ] {
        let img = render_points(
            &cloud,
            &cam,
            &SplatStyle {
                background: bg,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(img.as_raw().chunks(3).all(|p| p == [250, 250, 250]));
    }
    // Bad requests are errors, not panics.
    let bad = Camera {
        intrinsics: Intrinsics {
            width: 0,
            ..Intrinsics::kinect()
        },
        pose: Pose::identity(),
    };
    assert!(
        render_points(
            &Cloud::from_points(vec![[0.0, 0.0, 1.0]]),
            &bad,
            &SplatStyle::default()
        )
        .is_err()
    );
    let nan_size = SplatStyle {
        point_size: PointSize::Metres(f32::NAN),
        ..Default::default()
    };
    assert!(render_points(&Cloud::from_points(vec![[0.0, 0.0, 1.0]]), &cam, &nan_size).is_err());
}

#[test]
fn semantic_picture_from_sensor_and_camera() {
    let dir = out_dir("render");
    let cam = scene::sensor(1.0);
    let (cloud, hits) = scene::capture(&cam);
    let p = ClassPalette::paper();
    let objs = scene::objects();
    let table: Vec<u32> = hits
        .iter()
        .enumerate()
        .filter(|(_, h)| **h == Hit::Table)
        .map(|(i, _)| i as u32)
        .collect();
    let idx: Vec<Vec<u32>> = (0..objs.len()).map(|k| object_indices(&hits, k)).collect();
    let views: Vec<ObjectView> = (0..objs.len())
        .map(|k| {
            // The bowl is "unsure": shown as unknown.
            let label = if k == 4 {
                Label::Unknown
            } else {
                Label::Class {
                    index: p.index_of(objs[k].0).unwrap(),
                    confidence: Some(0.8),
                }
            };
            let text = if k == 4 {
                "unsure".to_owned()
            } else {
                format!("{} 0.80", objs[k].0)
            };
            ObjectView {
                points: &idx[k],
                label,
                text,
            }
        })
        .collect();
    let sensor = semantic_picture(
        &cloud,
        &table,
        &views,
        &p,
        View::Sensor(OrganizedStyle::default()),
        14.0,
    )
    .unwrap();
    let sensor = through_png(&sensor, &dir, "picture_sensor.png");
    let other = Camera::new(
        Intrinsics::kinect(),
        Pose::look_at([-0.6, -0.7, 0.5], [0.0, 0.0, 0.08], [0.0, 0.0, 1.0]).unwrap(),
    )
    .unwrap();
    let splat = SplatStyle {
        point_size: PointSize::Metres(0.006),
        ..Default::default()
    };
    let moved = semantic_picture(
        &cloud,
        &table,
        &views,
        &p,
        View::Camera(&other, splat),
        14.0,
    )
    .unwrap();
    let moved = through_png(&moved, &dir, "picture_camera.png");
    for img in [&sensor, &moved] {
        let count = |c: Rgba| {
            img.as_raw()
                .chunks(3)
                .filter(|q| q == &[c.r, c.g, c.b])
                .count()
        };
        // Box outlines are drawn in the full class colours, the unsure bowl in grey.
        for k in 0..4 {
            let c = p.colour(p.index_of(objs[k].0).unwrap());
            assert!(
                count(c) > 40,
                "object {k} colour {c:?} appears {} times",
                count(c)
            );
        }
        assert!(count(palette::UNKNOWN) > 200);
    }
    // Seen from the sensor, nothing is depth shaded: the table is exactly the table colour.
    let table_px = sensor
        .as_raw()
        .chunks(3)
        .filter(|q| q == &[palette::TABLE.r, palette::TABLE.g, palette::TABLE.b])
        .count();
    assert!(table_px > 10_000, "{table_px} table pixels");
    // An object index outside the cloud is an error, not a panic.
    let bad = [ObjectView {
        points: &[u32::MAX],
        label: Label::Unknown,
        text: String::new(),
    }];
    assert!(
        semantic_picture(
            &cloud,
            &[],
            &bad,
            &p,
            View::Sensor(OrganizedStyle::default()),
            14.0
        )
        .is_err()
    );
}
