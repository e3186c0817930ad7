//! Development look at why a real labelled object is far from the training codes: for each
//! object of a categories file (`data/mosd/categories.tsv`) in labelled mOSD-convention scenes,
//! the segment holding most of its points is described as the live pipeline describes it, and
//! its novelty, its shape values and its nearest training codes (the GP's training rows: the
//! turntable views, `T`, then the heap views, `H`) are printed with each distance split into
//! its Bag-of-Words and (weighted) shape parts, as the novelty model weighs them.
//!
//! ```text
//! cargo run --release -p gpsort-compose --example scene_neighbours -- MODEL SCENE_DIR CATEGORIES [SCENE…]
//! ```

use std::path::PathBuf;

mod common;

use gpsort_compose::bundle::Bundle;
use gpsort_compose::pieces::TrueCategories;
use gpsort_compose::pipeline::describe_scene;
use gpsort_compose::study::MIN_OBJECT_POINTS;
use gpsort_features::shape::SHAPE_LEN;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [model, dir, categories, only @ ..] = args.as_slice() else {
        return Err("usage: scene_neighbours MODEL SCENE_DIR CATEGORIES [SCENE…]".into());
    };
    let bundle = Bundle::load(&PathBuf::from(model))?;
    let describer = bundle.describer();
    let novelty = bundle.novelty.clone().ok_or("the model has no novelty")?;
    let gpsort_classify::Model::Gp(gp) = &bundle.gp.model else {
        return Err("the model's GP is not a GP".into());
    };
    let classes = bundle.gp.classes.names.clone();
    if !bundle.descriptors.shape {
        return Err("the model's codes have no shape part".into());
    }
    let x = gp.train_x();
    // The novelty model holds the turntable views, the GP's first rows (a category taught
    // later adds codes to both, and would be counted here as turntable views).
    let turntable = novelty.len();
    let rows: Vec<Vec<f32>> = (0..x.nrows())
        .map(|i| {
            let r: Vec<f32> = (0..x.ncols()).map(|j| x[(i, j)] as f32).collect();
            novelty.as_stored(&r).into_owned()
        })
        .collect();
    let bow = x.ncols() - SHAPE_LEN;
    let cats = TrueCategories::read(&PathBuf::from(categories))?;
    let wanted = |scene: &str| only.is_empty() || only.iter().any(|s| s == scene);
    common::for_each_labelled_scene(dir, &cats, wanted, |labelled| {
        let scene = labelled.name;
        let truth = &labelled.truth;
        let (_, described) = describe_scene(
            &labelled.cloud,
            &gpsort_segment::Params::default(),
            &describer,
            MIN_OBJECT_POINTS,
        )?;
        for (&object, category) in labelled.objects {
            let best = common::segment_holding(&described, truth, object);
            let Some(code) = best.and_then(|d| d.code.as_ref()) else {
                println!("{scene} {object} ({category}): no described segment");
                continue;
            };
            let stored = novelty.as_stored(code);
            let shape: Vec<String> = code[bow..].iter().map(|v| format!("{v:.2}")).collect();
            println!(
                "{scene} {object} ({category}): novelty {:.2}, shape [{}]",
                novelty.novelty(code)?,
                shape.join(" ")
            );
            let mut near: Vec<(f32, f32, usize)> = rows
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let d = |a: usize, b: usize| {
                        (a..b).map(|j| (r[j] - stored[j]).powi(2)).sum::<f32>()
                    };
                    (d(0, bow), d(bow, r.len()), i)
                })
                .collect();
            near.sort_by(|a, b| (a.0 + a.1).total_cmp(&(b.0 + b.1)));
            for &(b, s, i) in near.iter().take(5) {
                let shape: Vec<String> = (bow..x.ncols())
                    .map(|j| format!("{:.2}", x[(i, j)]))
                    .collect();
                println!(
                    "    {} {} {:>5}: d {:.2} (bow {:.2}, shape {:.2}) shape [{}]",
                    classes[gp.train_y()[i]],
                    if i < turntable { "T" } else { "H" },
                    i,
                    (b + s).sqrt(),
                    b.sqrt(),
                    s.sqrt(),
                    shape.join(" ")
                );
            }
        }
        Ok(())
    })
}
