//! The perception of the paper, end to end: segment the table top, describe each object view
//! with FPFH, encode it against the codebook, classify the code.

use gpsort_cloud::Cloud;
use gpsort_cloud::filter::voxel_grid;
use gpsort_features::shape::{self, Plane as TablePlane, SHAPE_LEN};
use gpsort_features::{Codebook, Encoder, describe};
use gpsort_segment::{Params as SegmentParams, Segmentation, Table, segment, segment_with_table};

use std::sync::Arc;

use crate::novelty::NoveltyModel;
use crate::training::DescriptorSpec;
use gpsort_sort::Belief;
use gpsort_sort::clearance::clearances;
use gpsort_sort::perception::{BoxError, Detection, Perception};

/// Anything that turns one view's code into a class belief (the GP, the SVM, …).
pub trait ViewClassifier {
    /// Class names, in the order of the belief's probabilities.
    fn classes(&self) -> &[String];

    /// Belief about one view from its code.
    fn classify(&self, code: &[f32]) -> Result<Belief, BoxError>;

    /// Beliefs about many views at once (all objects of an observation); classifiers whose
    /// cost amortises over a batch override this.
    fn classify_all(&self, codes: &[&[f32]]) -> Result<Vec<Belief>, BoxError> {
        codes.iter().map(|c| self.classify(c)).collect()
    }
}

/// Turns an object's points into its Bag-of-Words code.
#[derive(Clone, Debug)]
pub struct Describer {
    /// How views are described: FPFH and normal parameters, the voxel leaf applied to each
    /// object view first, whether codes carry the view's global shape ([`shape_block`]) —
    /// the one spec training used, carried here rather than copied field by field.
    pub spec: DescriptorSpec,
    /// The codebook.
    pub codebook: Codebook,
    /// The encoder.
    pub encoder: Encoder,
    /// How unlike the training views a code is ([`crate::novelty`]); `None` for models
    /// without a novelty calibration.
    pub novelty: Option<Arc<NoveltyModel>>,
}

/// What each value of [`gpsort_features::shape`] is divided by before it joins a code: the
/// lengths by 10 cm, the ratios by 1. An L2-normalised Bag-of-Words code has unit length, so
/// this puts a few centimetres of height or width on the same footing as a clear change of
/// the local surface statistics under one isotropic kernel.
pub const SHAPE_SCALE: [f32; SHAPE_LEN] = [0.1, 0.1, 0.1, 1.0, 1.0];

/// A shape descriptor scaled to join a code ([`SHAPE_SCALE`]).
pub fn shape_block(values: &[f32; SHAPE_LEN]) -> [f32; SHAPE_LEN] {
    std::array::from_fn(|i| values[i] / SHAPE_SCALE[i])
}

/// A view's FPFH rows (flattened) and its shape above its table ([`Describer::rows_and_shape`]).
pub type RowsAndShape = (Vec<f32>, [f32; SHAPE_LEN]);

/// Why an object view has no code.
#[derive(Debug, thiserror::Error)]
pub enum DescribeError {
    /// Too few valid descriptors to encode.
    #[error("object view has {0} valid descriptors; need at least 1")]
    NoDescriptors(usize),
    /// The describer appends the shape, which needs the table the view stands on.
    #[error("this model describes shape above the table, and no table plane was given")]
    NoTable,
    /// A descriptor stage failed.
    #[error(transparent)]
    Features(#[from] gpsort_features::Error),
    /// The voxel grid failed.
    #[error(transparent)]
    Voxel(#[from] gpsort_cloud::filter::VoxelError),
}

impl Describer {
    /// The FPFH rows of an object view, flattened (after the optional voxel grid).
    pub fn descriptors(&self, object: &Cloud) -> Result<Vec<f32>, DescribeError> {
        Self::rows_of(object, &self.spec)
    }

    /// The valid FPFH rows of `object`, flattened, after the spec's voxel grid (if any).
    pub fn rows_of(object: &Cloud, spec: &DescriptorSpec) -> Result<Vec<f32>, DescribeError> {
        let d = match spec.voxel {
            Some(leaf) => describe(&voxel_grid(object, [leaf; 3], 0)?.cloud, &spec.fpfh)?,
            None => describe(object, &spec.fpfh)?,
        };
        if d.valid_count() == 0 {
            return Err(DescribeError::NoDescriptors(0));
        }
        Ok(d.valid_rows().flatten().copied().collect())
    }

    /// The valid FPFH rows of `object` ([`Describer::rows_of`]) and its shape above `table`:
    /// what a training view keeps of an object, simulated, real or cut from a heap.
    pub fn rows_and_shape(
        object: &Cloud,
        table: &TablePlane,
        spec: &DescriptorSpec,
    ) -> Result<RowsAndShape, DescribeError> {
        let rows = Self::rows_of(object, spec)?;
        Ok((rows, shape::describe_cloud(object, table)?))
    }

    /// How unlike the training views `code` is, as a multiple of the calibrated threshold
    /// (`None` without a novelty model).
    pub fn novelty(&self, code: &[f32]) -> Result<Option<f64>, crate::novelty::NoveltyError> {
        self.novelty.as_ref().map(|m| m.novelty(code)).transpose()
    }

    /// `belief` about the view of `code`, with its novelty set.
    pub fn with_novelty(&self, belief: Belief, code: &[f32]) -> Result<Belief, BoxError> {
        Ok(belief.with_novelty(self.novelty(code)?))
    }

    /// The code of an object view (for a describer without shape; see [`Describer::code_on`]).
    pub fn code(&self, object: &Cloud) -> Result<Vec<f32>, DescribeError> {
        self.code_on(object, None)
    }

    /// The code of an object view standing on `table` (needed when the spec's [`DescriptorSpec::shape`](crate::training::DescriptorSpec::shape) is on).
    pub fn code_on(
        &self,
        object: &Cloud,
        table: Option<&TablePlane>,
    ) -> Result<Vec<f32>, DescribeError> {
        let rows = self.descriptors(object)?;
        let mut code = self.encoder.encode(&self.codebook, &rows)?;
        if self.spec.shape {
            let table = table.ok_or(DescribeError::NoTable)?;
            code.extend(shape_block(&shape::describe_cloud(object, table)?));
        }
        Ok(code)
    }
}

/// Time one frame's description and classification took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Cutting out each object, FPFH and the code.
    pub describe: std::time::Duration,
    /// The classifier.
    pub classify: std::time::Duration,
}

/// Segmentation, description and classification in one [`Perception`].
pub struct Pipeline<C> {
    /// Segmentation parameters.
    pub segment: SegmentParams,
    /// Description and encoding.
    pub describer: Describer,
    /// The classifier.
    pub classifier: C,
    /// Objects with fewer points than this are ignored (sensor debris).
    pub min_points: usize,
    /// The table and the segments of the latest observation, for [`Perception::merge`].
    last: Option<LastObservation>,
}

/// What [`Perception::merge`] needs to know about the observation its parts came from.
struct LastObservation {
    table: TablePlane,
    /// Every segment of at least `min_points` points.
    segments: Vec<Vec<u32>>,
}

/// One segmented object of an observation, described.
#[derive(Clone, Debug)]
pub struct DescribedObject {
    /// Its points on the input grid.
    pub pixels: Vec<u32>,
    /// Their centroid.
    pub centroid: gpsort_cloud::Point,
    /// Its code (`None`: a fragment, or too thin to describe).
    pub code: Option<Vec<f32>>,
    /// Distance to the nearest other segmented object, metres, up to
    /// [`CLEARANCE_CAP`](gpsort_sort::clearance::CLEARANCE_CAP).
    pub clearance: f32,
}

/// Segment `cloud` and describe every object of at least `min_points` points; also returns the
/// segmentation (`None` when the cloud has no valid point at all: an empty table).
pub fn describe_scene(
    cloud: &Cloud,
    params: &SegmentParams,
    describer: &Describer,
    min_points: usize,
) -> Result<(Option<Segmentation>, Vec<DescribedObject>), BoxError> {
    let seg = match segment(cloud, params) {
        Ok(s) => s,
        // An empty table is an answer, not a failure.
        Err(gpsort_segment::Error::NoValidPoints { .. }) => return Ok((None, Vec::new())),
        Err(e) => return Err(e.into()),
    };
    let objects = describe_objects(cloud, &seg, describer, min_points)?;
    Ok((Some(seg), objects))
}

/// Describe every object of `seg` (a segmentation of `cloud`) of at least `min_points` points,
/// standing on its table. Fragments get no code (a uniform belief when classified).
pub fn describe_objects(
    cloud: &Cloud,
    seg: &Segmentation,
    describer: &Describer,
    min_points: usize,
) -> Result<Vec<DescribedObject>, BoxError> {
    let plane = seg.table.plane;
    let table = TablePlane::new(plane.normal, plane.d);
    // Clearance counts every segment, debris included: a fragment beside an object means the
    // object is not whole or not alone.
    let all: Vec<&[u32]> = seg.objects.iter().map(|o| o.indices.as_slice()).collect();
    let clearance = clearances(cloud, &all);
    let mut out = Vec::new();
    for (obj, &clearance) in seg
        .objects
        .iter()
        .zip(&clearance)
        .filter(|(o, _)| o.indices.len() >= min_points)
    {
        // A fragment (a piece too small or too thin to describe, see gpsort_segment's
        // `Object::fragment`) and a view without descriptors are still objects to sort, but
        // no evidence of a class: no code, so a uniform belief.
        let code = if obj.fragment {
            None
        } else {
            let view = cloud.select(obj.indices.clone()).cloud;
            match describer.code_on(&view, Some(&table)) {
                Ok(code) => Some(code),
                Err(DescribeError::NoDescriptors(_)) => None,
                Err(e) => return Err(e.into()),
            }
        };
        out.push(DescribedObject {
            pixels: obj.indices.clone(),
            centroid: obj.centroid,
            code,
            clearance,
        });
    }
    Ok(out)
}

impl<C> Pipeline<C> {
    /// A pipeline of these parts.
    pub fn new(
        segment: SegmentParams,
        describer: Describer,
        classifier: C,
        min_points: usize,
    ) -> Self {
        Pipeline {
            segment,
            describer,
            classifier,
            min_points,
            last: None,
        }
    }
}

impl<C: ViewClassifier> Pipeline<C> {
    /// Segment `cloud` and classify every object (all codes in one batch); also returns the
    /// segmentation (`None` when the cloud has no valid point at all).
    pub fn detect(
        &self,
        cloud: &Cloud,
    ) -> Result<(Option<Segmentation>, Vec<Detection>), BoxError> {
        let Some(seg) = self.segment_scene(cloud)? else {
            return Ok((None, Vec::new()));
        };
        let (detections, _) = self.classify_segmented(cloud, &seg)?;
        Ok((Some(seg), detections))
    }

    /// The first half of [`Pipeline::detect`]: segment `cloud` (`None` when it has no valid
    /// point at all: an empty scene is an answer, not a failure). Split out, with
    /// [`Pipeline::classify_segmented`], so that a stream can segment one frame while it
    /// classifies the one before.
    pub fn segment_scene(&self, cloud: &Cloud) -> Result<Option<Segmentation>, BoxError> {
        match segment(cloud, &self.segment) {
            Ok(s) => Ok(Some(s)),
            Err(gpsort_segment::Error::NoValidPoints { .. }) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// [`Pipeline::segment_scene`] for a stream of frames from one camera
    /// ([`segment_following`] with this pipeline's parameters).
    pub fn segment_following(
        &self,
        cloud: &Cloud,
        prior: &mut Option<Table>,
    ) -> Result<Option<Segmentation>, BoxError> {
        segment_following(cloud, &self.segment, prior)
    }

    /// The second half of [`Pipeline::detect`]: describe and classify the objects of `seg`
    /// (of at least `min_points` points, in the segmentation's order; a view too thin to
    /// describe gets a uniform belief), with the time each step took.
    pub fn classify_segmented(
        &self,
        cloud: &Cloud,
        seg: &Segmentation,
    ) -> Result<(Vec<Detection>, StepTimes), BoxError> {
        let t = std::time::Instant::now();
        let objects = describe_objects(cloud, seg, &self.describer, self.min_points)?;
        let describe = t.elapsed();
        let t = std::time::Instant::now();
        let detections = self.classify_objects(objects)?;
        Ok((
            detections,
            StepTimes {
                describe,
                classify: t.elapsed(),
            },
        ))
    }

    /// Classify described objects, all codes in one batch (the GP's cost amortises over the
    /// views); an object without a code gets a uniform belief.
    pub fn classify_objects(
        &self,
        objects: Vec<DescribedObject>,
    ) -> Result<Vec<Detection>, BoxError> {
        let described: Vec<&[f32]> = objects.iter().filter_map(|o| o.code.as_deref()).collect();
        let mut beliefs = self
            .classifier
            .classify_all(&described)?
            .into_iter()
            .zip(&described)
            .map(|(b, code)| self.describer.with_novelty(b, code))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter();
        let uniform = Belief::uniform(self.classifier.classes().len());
        Ok(objects
            .into_iter()
            .map(|o| Detection {
                belief: match o.code {
                    Some(_) => beliefs.next().expect("one belief per code"),
                    None => uniform.clone(),
                },
                pixels: o.pixels,
                centroid: o.centroid,
                clearance: o.clearance,
            })
            .collect())
    }

    /// Classify one segmented object ([`crate::views::ObjectView`]: its points and the table
    /// under it), as a scene of one object: coded on its table, its detection's pixels every
    /// point of the view, its centroid in the view's frame, standing alone.
    pub fn classify_view(&self, view: &crate::views::ObjectView) -> Result<Detection, BoxError> {
        let code = self.describer.code_on(&view.cloud, Some(&view.table))?;
        let object = DescribedObject {
            pixels: (0..view.cloud.len() as u32).collect(),
            centroid: centroid_of(&view.cloud).ok_or("the view has no valid point")?,
            code: Some(code),
            clearance: gpsort_sort::clearance::CLEARANCE_CAP,
        };
        Ok(self
            .classify_objects(vec![object])?
            .pop()
            .expect("one detection per object"))
    }
}

impl<C: ViewClassifier> Perception for Pipeline<C> {
    fn classes(&self) -> &[String] {
        self.classifier.classes()
    }

    fn perceive(&mut self, cloud: &Cloud) -> Result<Vec<Detection>, BoxError> {
        Ok(self.perceive_scene(cloud)?.1)
    }

    fn merge(&mut self, cloud: &Cloud, parts: &[Detection]) -> Result<Option<Detection>, BoxError> {
        self.merge_parts(cloud, parts)
    }
}

impl<C: ViewClassifier> Pipeline<C> {
    /// [`Perception::perceive`], also giving the indices of the table's points (for pictures
    /// of the observation).
    pub fn perceive_scene(
        &mut self,
        cloud: &Cloud,
    ) -> Result<(Vec<u32>, Vec<Detection>), BoxError> {
        let (seg, detections) = self.detect(cloud)?;
        let table = seg.as_ref().map_or_else(Vec::new, |s| {
            s.labels
                .iter()
                .enumerate()
                .filter(|(_, l)| **l == gpsort_segment::LABEL_TABLE)
                .map(|(i, _)| i as u32)
                .collect()
        });
        self.last = seg.map(|seg| LastObservation {
            table: TablePlane::new(seg.table.plane.normal, seg.table.plane.d),
            segments: seg
                .objects
                .into_iter()
                .filter(|o| o.indices.len() >= self.min_points)
                .map(|o| o.indices)
                .collect(),
        });
        Ok((table, detections))
    }

    fn merge_parts(
        &mut self,
        cloud: &Cloud,
        parts: &[Detection],
    ) -> Result<Option<Detection>, BoxError> {
        let Some(last) = &self.last else {
            return Ok(None);
        };
        let mut pixels: Vec<u32> = parts
            .iter()
            .flat_map(|d| d.pixels.iter().copied())
            .collect();
        pixels.sort_unstable();
        pixels.dedup();
        let view = cloud.select(pixels.clone()).cloud;
        let Some(centroid) = centroid_of(&view) else {
            return Ok(None);
        };
        let belief = match self.describer.code_on(&view, Some(&last.table)) {
            Ok(code) => self
                .describer
                .with_novelty(self.classifier.classify(&code)?, &code)?,
            Err(DescribeError::NoDescriptors(_)) => {
                Belief::uniform(self.classifier.classes().len())
            }
            Err(e) => return Err(e.into()),
        };
        // Clear of everything that is not one of the parts.
        let others: Vec<&[u32]> = last
            .segments
            .iter()
            .filter(|s| s.first().is_some_and(|i| pixels.binary_search(i).is_err()))
            .map(Vec::as_slice)
            .collect();
        let mut sets = vec![pixels.as_slice()];
        sets.extend(others);
        let clearance = clearances(cloud, &sets)[0];
        Ok(Some(Detection {
            pixels,
            centroid,
            belief,
            clearance,
        }))
    }
}

/// Mean of a cloud's valid points (`None`: none is valid).
fn centroid_of(cloud: &Cloud) -> Option<gpsort_cloud::Point> {
    let mut sum = [0f64; 3];
    let mut n = 0usize;
    for (_, p) in cloud.valid_points() {
        for k in 0..3 {
            sum[k] += f64::from(p[k]);
        }
        n += 1;
    }
    (n > 0).then(|| sum.map(|s| (s / n as f64) as f32))
}

impl<T: ViewClassifier + ?Sized> ViewClassifier for &T {
    fn classes(&self) -> &[String] {
        (**self).classes()
    }

    fn classify(&self, code: &[f32]) -> Result<Belief, BoxError> {
        (**self).classify(code)
    }

    fn classify_all(&self, codes: &[&[f32]]) -> Result<Vec<Belief>, BoxError> {
        (**self).classify_all(codes)
    }
}

/// Segment one frame of a stream from one camera: start from the table `prior` found in the
/// previous frame — verified and refined, searched for again when it no longer fits
/// ([`segment_with_table`]) — and leave this frame's table in it for the next. A frame with
/// no valid point gives `None` and one that fails an error; both clear `prior`, so that the
/// next frame searches afresh rather than trusting a table nobody saw since.
pub fn segment_following(
    cloud: &Cloud,
    params: &SegmentParams,
    prior: &mut Option<Table>,
) -> Result<Option<Segmentation>, BoxError> {
    let found = match prior.as_ref() {
        Some(table) => segment_with_table(cloud, params, table),
        None => segment(cloud, params),
    };
    let seg = match found {
        Ok(s) => Some(s),
        Err(gpsort_segment::Error::NoValidPoints { .. }) => None,
        Err(e) => {
            *prior = None;
            return Err(e.into());
        }
    };
    *prior = seg.as_ref().map(|s| s.table.clone());
    Ok(seg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_segment::TableSource;

    /// A real mOSD scene (Kinect), shipped with the repository.
    fn scene() -> Cloud {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mosd/learn33.pcd");
        gpsort_cloud::io::read(&path).expect("data/mosd/learn33.pcd")
    }

    #[test]
    fn a_stream_searches_once_then_follows_its_table_and_forgets_it_on_an_empty_frame() {
        let cloud = scene();
        let params = SegmentParams::default();
        let mut prior = None;
        let first = segment_following(&cloud, &params, &mut prior)
            .unwrap()
            .expect("a segmentation");
        assert_eq!(first.table_source, TableSource::Search);
        assert_eq!(prior.as_ref(), Some(&first.table));
        let second = segment_following(&cloud, &params, &mut prior)
            .unwrap()
            .expect("a segmentation");
        assert_eq!(second.table_source, TableSource::Prior);
        // The same frame again: the table it follows is the one it found.
        assert_eq!(second.objects.len(), first.objects.len());
        let dot: f32 = first
            .table
            .plane
            .normal
            .iter()
            .zip(second.table.plane.normal)
            .map(|(x, y)| x * y)
            .sum();
        assert!(dot > 0.999, "{dot}");
        // A frame with nothing valid: no segmentation, and the next frame searches again.
        let mut empty = cloud.clone();
        for i in 0..empty.len() {
            empty.invalidate(i);
        }
        assert!(
            segment_following(&empty, &params, &mut prior)
                .unwrap()
                .is_none()
        );
        assert!(prior.is_none());
        let again = segment_following(&cloud, &params, &mut prior)
            .unwrap()
            .expect("a segmentation");
        assert_eq!(again.table_source, TableSource::Search);
    }
}
