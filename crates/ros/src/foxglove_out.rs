//! Results for Foxglove: the same four channels go to an MCAP file ([`McapRecorder`]) or live
//! over Foxglove's WebSocket protocol ([`LiveServer`]), through the `foxglove` SDK's well-known
//! schemas (protobuf).
//!
//! Channels, all in the sensor's frame:
//! - `/gpsort/input` — `foxglove.PointCloud`, the valid points in their own colour (grey if none);
//! - `/gpsort/table` — `foxglove.PointCloud`, the table's points in the table colour;
//! - `/gpsort/objects` — `foxglove.PointCloud`, every object's points in its class colour;
//! - `/gpsort/scene` — `foxglove.SceneUpdate`: clear everything, then one entity per object
//!   with a translucent box and a text label "class probability".
//!
//! A sorting episode logs one frame per step; the step number is kept in each entity's
//! metadata and frames are spaced in time so that Foxglove's timeline steps through them.

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::messages::{
    Color, CubePrimitive, KeyValuePair, PackedElementField, PointCloud, Pose, Quaternion,
    SceneEntity, SceneEntityDeletion, SceneUpdate, TextPrimitive, Timestamp, Vector3,
    packed_element_field::NumericType, scene_entity_deletion,
};
use foxglove::{Channel, Context, McapWriterHandle, WebSocketServerHandle};
use gpsort_atomic::AtomicFile;
use gpsort_cloud::{Cloud, Rgba};

use crate::WriteError;
use crate::label::Labelling;
use crate::markers::up_axis;

/// Topic of the input cloud.
pub const INPUT_TOPIC: &str = "/gpsort/input";
/// Topic of the table's points.
pub const TABLE_TOPIC: &str = "/gpsort/table";
/// Topic of the objects' points.
pub const OBJECTS_TOPIC: &str = "/gpsort/objects";
/// Topic of boxes and labels.
pub const SCENE_TOPIC: &str = "/gpsort/scene";

/// Colour of input points that have none.
const GREY: Rgba = Rgba::rgb(160, 160, 160);

/// What to draw for one frame.
#[derive(Clone, Copy, Debug)]
pub struct SceneFrame<'a> {
    /// When (nanoseconds since the epoch, or since the start of an episode).
    pub time_ns: u64,
    /// The sensor's frame id.
    pub frame_id: &'a str,
    /// The observed cloud.
    pub cloud: &'a Cloud,
    /// What was found in it.
    pub labelling: &'a Labelling,
    /// Sorting step, for episodes.
    pub step: Option<u32>,
    /// Colour of the table's points.
    pub table_colour: Rgba,
}

/// The four channels on one Foxglove context.
pub struct SceneChannels {
    input: Channel<PointCloud>,
    table: Channel<PointCloud>,
    objects: Channel<PointCloud>,
    scene: Channel<SceneUpdate>,
}

fn timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

fn colour(c: Rgba, alpha: f64) -> Color {
    Color {
        r: c.r as f64 / 255.0,
        g: c.g as f64 / 255.0,
        b: c.b as f64 / 255.0,
        a: alpha,
    }
}

fn identity_pose(position: [f64; 3]) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: position[0],
            y: position[1],
            z: position[2],
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// Points as `x y z` float32 and `red green blue alpha` uint8, 16 bytes each: Foxglove's
/// "RGBA (separate fields)" colour mode.
fn point_cloud<I>(time_ns: u64, frame_id: &str, points: I) -> PointCloud
where
    I: Iterator<Item = ([f32; 3], Rgba)>,
{
    let mut data = Vec::new();
    for (p, c) in points {
        for v in p {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&[c.r, c.g, c.b, c.a]);
    }
    let field = |name: &str, offset: u32, t: NumericType| PackedElementField {
        name: name.into(),
        offset,
        r#type: t as i32,
    };
    PointCloud {
        timestamp: Some(timestamp(time_ns)),
        frame_id: frame_id.into(),
        pose: Some(identity_pose([0.0; 3])),
        point_stride: 16,
        fields: vec![
            field("x", 0, NumericType::Float32),
            field("y", 4, NumericType::Float32),
            field("z", 8, NumericType::Float32),
            field("red", 12, NumericType::Uint8),
            field("green", 13, NumericType::Uint8),
            field("blue", 14, NumericType::Uint8),
            field("alpha", 15, NumericType::Uint8),
        ],
        data: data.into(),
    }
}

/// Check every object's indices against the cloud before drawing anything.
pub fn check_indices(cloud: &Cloud, labelling: &Labelling) -> Result<(), WriteError> {
    let len = cloud.len();
    let bad = |object: usize, index: u32| WriteError::BadIndex { object, index, len };
    if let Some(&i) = labelling.table.iter().find(|&&i| i as usize >= len) {
        return Err(bad(usize::MAX, i));
    }
    for (k, o) in labelling.objects.iter().enumerate() {
        if let Some(&i) = o.indices.iter().find(|&&i| i as usize >= len) {
            return Err(bad(k, i));
        }
    }
    Ok(())
}

impl SceneChannels {
    /// Create the channels on `ctx`.
    pub fn new(ctx: &Arc<Context>) -> Self {
        SceneChannels {
            input: ctx.channel_builder(INPUT_TOPIC).build(),
            table: ctx.channel_builder(TABLE_TOPIC).build(),
            objects: ctx.channel_builder(OBJECTS_TOPIC).build(),
            scene: ctx.channel_builder(SCENE_TOPIC).build(),
        }
    }

    /// Log one frame on all four channels.
    pub fn log(&self, f: &SceneFrame<'_>) -> Result<(), WriteError> {
        check_indices(f.cloud, f.labelling)?;
        let cloud = f.cloud;
        let own = cloud.rgba();
        let input = point_cloud(
            f.time_ns,
            f.frame_id,
            cloud
                .valid_points()
                .map(|(i, p)| (p, own.map_or(GREY, |c| Rgba { a: 255, ..c[i] }))),
        );
        let table = point_cloud(
            f.time_ns,
            f.frame_id,
            f.labelling
                .table
                .iter()
                .filter_map(|&i| cloud.point(i as usize))
                .map(|p| (p, f.table_colour)),
        );
        let objects = point_cloud(
            f.time_ns,
            f.frame_id,
            f.labelling.objects.iter().flat_map(|o| {
                o.indices
                    .iter()
                    .filter_map(|&i| cloud.point(i as usize))
                    .map(move |p| (p, o.colour))
            }),
        );
        self.input.log_with_time(&input, f.time_ns);
        self.table.log_with_time(&table, f.time_ns);
        self.objects.log_with_time(&objects, f.time_ns);
        self.scene.log_with_time(&self.scene_update(f), f.time_ns);
        Ok(())
    }

    fn scene_update(&self, f: &SceneFrame<'_>) -> SceneUpdate {
        let up = up_axis(f.frame_id);
        let metadata = f
            .step
            .map(|s| KeyValuePair {
                key: "step".into(),
                value: s.to_string(),
            })
            .into_iter()
            .collect::<Vec<_>>();
        let entities = f
            .labelling
            .objects
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let centre = o.bbox.centre();
                let size = o.bbox.size();
                let half_up: f32 = (0..3).map(|i| 0.5 * size[i] * up[i].abs()).sum();
                let label_at: [f64; 3] =
                    std::array::from_fn(|i| (centre[i] + (half_up + 0.04) * up[i]) as f64);
                let mut meta = metadata.clone();
                meta.push(KeyValuePair {
                    key: "class".into(),
                    value: o.class.clone(),
                });
                meta.push(KeyValuePair {
                    key: "probability".into(),
                    value: format!("{:.4}", o.probability),
                });
                SceneEntity {
                    timestamp: Some(timestamp(f.time_ns)),
                    frame_id: f.frame_id.into(),
                    id: format!("object-{k}"),
                    lifetime: None,
                    frame_locked: false,
                    metadata: meta,
                    cubes: vec![CubePrimitive {
                        pose: Some(identity_pose(centre.map(f64::from))),
                        size: Some(Vector3 {
                            x: (size[0] as f64).max(0.005),
                            y: (size[1] as f64).max(0.005),
                            z: (size[2] as f64).max(0.005),
                        }),
                        color: Some(colour(o.colour, 0.35)),
                    }],
                    texts: vec![TextPrimitive {
                        pose: Some(identity_pose(label_at)),
                        billboard: true,
                        font_size: 16.0,
                        scale_invariant: true,
                        color: Some(colour(o.colour, 1.0)),
                        text: o.caption(),
                    }],
                    ..Default::default()
                }
            })
            .collect();
        SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: Some(timestamp(f.time_ns)),
                r#type: scene_entity_deletion::Type::All as i32,
                id: String::new(),
            }],
            entities,
        }
    }
}

/// Writes a Foxglove-viewable MCAP recording, atomically: the file appears complete at
/// [`McapRecorder::finish`], never half-written.
pub struct McapRecorder {
    path: PathBuf,
    // Kept alive: the channels and the writer belong to it.
    _ctx: Arc<Context>,
    channels: SceneChannels,
    writer: McapWriterHandle<BufWriter<AtomicFile>>,
    frames: u64,
}

impl McapRecorder {
    /// Start a recording to be written at `path`.
    pub fn create(path: &Path) -> Result<McapRecorder, WriteError> {
        let io = |source| WriteError::Io {
            path: path.to_owned(),
            source,
        };
        let tmp = AtomicFile::create(path).map_err(io)?;
        let ctx = Context::new();
        let writer =
            ctx.mcap_writer()
                .create(BufWriter::new(tmp))
                .map_err(|e| WriteError::Mcap {
                    path: path.to_owned(),
                    message: e.to_string(),
                })?;
        let channels = SceneChannels::new(&ctx);
        Ok(McapRecorder {
            path: path.to_owned(),
            _ctx: ctx,
            channels,
            writer,
            frames: 0,
        })
    }

    /// Add one frame.
    pub fn write(&mut self, frame: &SceneFrame<'_>) -> Result<(), WriteError> {
        self.channels.log(frame)?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Close the MCAP (summary, footer) and move it into place; returns the frame count.
    pub fn finish(self) -> Result<u64, WriteError> {
        let path = self.path.clone();
        let mcap = |message: String| WriteError::Mcap {
            path: path.clone(),
            message,
        };
        let buf = self.writer.close().map_err(|e| mcap(e.to_string()))?;
        let tmp = buf.into_inner().map_err(|e| mcap(e.to_string()))?;
        tmp.commit().map_err(|source| WriteError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(self.frames)
    }
}

/// A Foxglove WebSocket server showing the same channels live.
pub struct LiveServer {
    _ctx: Arc<Context>,
    channels: SceneChannels,
    handle: Option<WebSocketServerHandle>,
}

impl LiveServer {
    /// Listen on `host:port` (`port` 0 picks a free one). Use 127.0.0.1 unless the viewer is on
    /// another machine: the protocol has no authentication.
    pub fn start(host: &str, port: u16) -> Result<LiveServer, WriteError> {
        let ctx = Context::new();
        let handle = foxglove::WebSocketServer::new()
            .name("gpsort")
            .context(&ctx)
            .bind(host, port)
            .start_blocking()
            .map_err(|e| WriteError::Mcap {
                path: PathBuf::from(format!("ws://{host}:{port}")),
                message: e.to_string(),
            })?;
        let channels = SceneChannels::new(&ctx);
        Ok(LiveServer {
            _ctx: ctx,
            channels,
            handle: Some(handle),
        })
    }

    /// The port actually bound.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, |h| h.port())
    }

    /// Number of connected viewers.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Send one frame to every connected viewer.
    pub fn send(&self, frame: &SceneFrame<'_>) -> Result<(), WriteError> {
        self.channels.log(frame)
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            let _ = h.stop();
        }
    }
}
