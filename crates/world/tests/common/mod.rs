//! Models the world's test files share: a procedural instance, and a plain red box.

// Each test file compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::sync::Arc;

use gpsort_world::mesh::cuboid;
use gpsort_world::*;

/// The procedural instance of `category` drawn with `seed`.
pub fn model(category: Category, seed: u64) -> Arc<ObjectModel> {
    Arc::new(procedural::generate(category, seed).unwrap())
}

/// A matte red box of category "box" from corner `lo` to corner `hi`, instance `name`.
pub fn box_model(name: &str, lo: [f32; 3], hi: [f32; 3]) -> Arc<ObjectModel> {
    Arc::new(
        ObjectModel::new(
            "box",
            name,
            cuboid(lo, hi, 0),
            vec![Surface {
                rgb: [200, 10, 10],
                shiny: false,
            }],
            Vec::new(),
            Origin::Procedural { seed: 0 },
        )
        .unwrap(),
    )
}
