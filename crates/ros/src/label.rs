//! What this crate is told about a scene: plain data, per object its points, class, probability,
//! colour and box. How those were computed is someone else's business.

use gpsort_cloud::mosd::MosdLabel;
use gpsort_cloud::{Cloud, Point, Rgba};

use crate::pointcloud2::{Datatype, Header, PointCloud2, PointField};

/// An axis-aligned box in the cloud's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Point,
    /// Largest corner.
    pub max: Point,
}

impl Aabb {
    /// Centre.
    pub fn centre(&self) -> Point {
        std::array::from_fn(|k| 0.5 * (self.min[k] + self.max[k]))
    }

    /// Edge lengths.
    pub fn size(&self) -> Point {
        std::array::from_fn(|k| self.max[k] - self.min[k])
    }

    /// The box of the valid points among `indices` of `cloud`; `None` if there are none
    /// (indices out of range are ignored).
    pub fn of(cloud: &Cloud, indices: &[u32]) -> Option<Aabb> {
        let mut it = indices
            .iter()
            .filter(|&&i| (i as usize) < cloud.len())
            .filter_map(|&i| cloud.point(i as usize));
        let first = it.next()?;
        let (min, max) = it.fold((first, first), |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        });
        Some(Aabb { min, max })
    }
}

/// One object as the labeller sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledObject {
    /// Indices of its points in the cloud that was labelled.
    pub indices: Vec<u32>,
    /// Class name.
    pub class: String,
    /// Probability of that class, 0..=1.
    pub probability: f64,
    /// Colour to draw it in.
    pub colour: Rgba,
    /// Its box.
    pub bbox: Aabb,
}

impl LabelledObject {
    /// An object with the box of its valid points (a degenerate box at the origin if none is
    /// valid).
    pub fn new(
        cloud: &Cloud,
        indices: Vec<u32>,
        class: &str,
        probability: f64,
        colour: Rgba,
    ) -> Self {
        let bbox = Aabb::of(cloud, &indices).unwrap_or(Aabb {
            min: [0.0; 3],
            max: [0.0; 3],
        });
        LabelledObject {
            indices,
            class: class.to_owned(),
            probability,
            colour,
            bbox,
        }
    }

    /// The label drawn next to the object: `mug 0.87`.
    pub fn caption(&self) -> String {
        format!("{} {:.2}", self.class, self.probability)
    }
}

/// Everything said about one cloud: the table's points (may be empty) and the objects.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Labelling {
    /// Indices of the table's points.
    pub table: Vec<u32>,
    /// The objects.
    pub objects: Vec<LabelledObject>,
}

/// Anything that labels a cloud. Implemented for closures, so the binary can hand in its
/// perception pipeline and tests a stand-in.
pub trait Labeller {
    /// The labeller's error.
    type Error: std::fmt::Display;

    /// Label one cloud.
    fn label(&mut self, cloud: &Cloud) -> Result<Labelling, Self::Error>;
}

impl<F, E> Labeller for F
where
    F: FnMut(&Cloud) -> Result<Labelling, E>,
    E: std::fmt::Display,
{
    type Error = E;

    fn label(&mut self, cloud: &Cloud) -> Result<Labelling, E> {
        self(cloud)
    }
}

/// The cloud coloured by its labelling: objects in their colour, the table in `table`, the rest
/// in its own colour if it has one, else `other`. Labels (if any) are kept; a label channel is
/// added otherwise: 0 elsewhere, 1 table, 2 + k object k.
pub fn labelled_cloud(cloud: &Cloud, labelling: &Labelling, table: Rgba, other: Rgba) -> Cloud {
    let n = cloud.len();
    let mut colour: Vec<Rgba> = match cloud.rgba() {
        Some(c) => c.to_vec(),
        None => vec![other; n],
    };
    let mut label = vec![0u32; n];
    for &i in &labelling.table {
        if let Some(c) = colour.get_mut(i as usize) {
            *c = table;
            label[i as usize] = 1;
        }
    }
    for (k, o) in labelling.objects.iter().enumerate() {
        for &i in &o.indices {
            if let Some(c) = colour.get_mut(i as usize) {
                *c = o.colour;
                label[i as usize] = 2 + k as u32;
            }
        }
    }
    let mut out = cloud.clone();
    out.clear_extra_fields();
    out.set_rgba(colour, gpsort_cloud::RgbStorage::FloatRgb);
    out.set_labels(label);
    out
}

/// The message [`labelled_cloud`] followed by [`PointCloud2::from_cloud`] would give — fields
/// `x y z rgb label`, PCL layout — written in one pass without copying the cloud: this runs on
/// every frame the live node publishes (6 MB at 640×480).
pub fn labelled_pointcloud2(
    cloud: &Cloud,
    labelling: &Labelling,
    table: Rgba,
    other: Rgba,
    header: Header,
) -> PointCloud2 {
    let n = cloud.len();
    let mut label = vec![0u32; n];
    for &i in &labelling.table {
        if let Some(l) = label.get_mut(i as usize) {
            *l = 1;
        }
    }
    for (k, o) in labelling.objects.iter().enumerate() {
        for &i in &o.indices {
            if let Some(l) = label.get_mut(i as usize) {
                *l = 2 + k as u32;
            }
        }
    }
    let own = cloud.rgba();
    const STEP: usize = 20;
    let mut data = vec![0u8; n * STEP];
    for (i, (out, p)) in data.chunks_exact_mut(STEP).zip(cloud.xyz_raw()).enumerate() {
        let colour = match label[i] {
            0 => own.map_or(other, |c| c[i]),
            1 => table,
            k => labelling.objects[(k - 2) as usize].colour,
        };
        out[0..4].copy_from_slice(&p[0].to_le_bytes());
        out[4..8].copy_from_slice(&p[1].to_le_bytes());
        out[8..12].copy_from_slice(&p[2].to_le_bytes());
        out[12..16].copy_from_slice(&colour.to_packed().to_le_bytes());
        out[16..20].copy_from_slice(&label[i].to_le_bytes());
    }
    PointCloud2 {
        header,
        height: cloud.height() as u32,
        width: cloud.width() as u32,
        fields: vec![
            PointField::new("x", 0, Datatype::Float32),
            PointField::new("y", 4, Datatype::Float32),
            PointField::new("z", 8, Datatype::Float32),
            PointField::new("rgb", 12, Datatype::Float32),
            PointField::new("label", 16, Datatype::Uint32),
        ],
        is_bigendian: false,
        point_step: STEP as u32,
        row_step: (STEP * cloud.width()) as u32,
        data,
        is_dense: cloud.valid_count() == n,
    }
}

/// A stand-in labeller for tests and benches, not perception: it reads the ground truth that
/// comes with the cloud's `label` channel in the mOSD convention ([`gpsort_cloud::mosd`]: 1..=9
/// table, label / 10 = object id for labels from 20). Each object is called `object <id>` with probability 1 and drawn in
/// the instance colour of its id. A cloud without labels has no table and no objects.
pub fn truth_labelling(cloud: &Cloud) -> Labelling {
    let Some(labels) = cloud.labels() else {
        return Labelling::default();
    };
    let mut table = Vec::new();
    let mut by_id: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
    for (i, &l) in labels.iter().enumerate() {
        if !cloud.is_valid(i) {
            continue;
        }
        match gpsort_cloud::mosd::decode(l) {
            MosdLabel::Table => table.push(i as u32),
            MosdLabel::Object(id) => by_id.entry(id).or_default().push(i as u32),
            MosdLabel::Ignore => {}
        }
    }
    let objects = by_id
        .into_iter()
        .map(|(id, idx)| {
            let colour = gpsort_show::palette::instance_colour(id);
            LabelledObject::new(cloud, idx, &format!("object {id}"), 1.0, colour)
        })
        .collect();
    Labelling { table, objects }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_of_valid_points_only_and_closure_labeller() {
        let c = Cloud::from_points(vec![[0.0, 0.0, 1.0], [f32::NAN; 3], [1.0, 2.0, 3.0]]);
        let b = Aabb::of(&c, &[0, 1, 2, 99]).unwrap();
        assert_eq!(b.min, [0.0, 0.0, 1.0]);
        assert_eq!(b.centre(), [0.5, 1.0, 2.0]);
        assert_eq!(b.size(), [1.0, 2.0, 2.0]);
        assert_eq!(Aabb::of(&c, &[1]), None);
        let mut l = |cloud: &Cloud| -> Result<Labelling, String> {
            Ok(Labelling {
                table: vec![0],
                objects: vec![LabelledObject::new(
                    cloud,
                    vec![2],
                    "mug",
                    0.5,
                    Rgba::rgb(1, 2, 3),
                )],
            })
        };
        let lab = l.label(&c).unwrap();
        assert_eq!(lab.objects[0].caption(), "mug 0.50");
        let out = labelled_cloud(&c, &lab, Rgba::rgb(9, 9, 9), Rgba::rgb(0, 0, 0));
        assert_eq!(out.rgba().unwrap()[2], Rgba::rgb(1, 2, 3));
        assert_eq!(out.labels().unwrap(), &[1, 0, 2]);
    }

    #[test]
    fn one_pass_labelled_message_equals_the_two_step_one_on_the_real_scene() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/ros/learn0_160x120.pcd");
        let mut cloud = gpsort_cloud::io::read(&path).unwrap();
        let truth = truth_labelling(&cloud);
        assert!(truth.objects.len() >= 2 && !truth.table.is_empty());
        let (t, o) = (Rgba::rgb(9, 9, 9), Rgba::rgb(1, 1, 1));
        let header = Header {
            frame_id: "cam".into(),
            ..Header::default()
        };
        for with_colour in [true, false] {
            if !with_colour {
                cloud.clear_rgba();
            }
            let slow =
                PointCloud2::from_cloud(&labelled_cloud(&cloud, &truth, t, o), header.clone());
            let fast = labelled_pointcloud2(&cloud, &truth, t, o, header.clone());
            assert_eq!(fast, slow, "colour: {with_colour}");
        }
    }
}
