//! `gpsort sort --live SOURCE`: Algorithm 1 on a real table. Frames come from a folder they
//! arrive in, or a live ROS 1 / ROS 2 topic; the operator follows the loop on a local web page
//! (the view coloured by class, the one instruction now, buttons for done / could not / that is
//! not what I see); at the end the log, a picture per instruction and a summary are written.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use gpsort_cloud::Cloud;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::pipeline::{Pipeline, ViewClassifier};
use gpsort_report::pictures::instruction_picture as picture;
use gpsort_show::ClassPalette;
use gpsort_sort::goal::Goal;
use gpsort_sort::live::{Answer, Camera, Instruction, LiveConfig, LiveTable, Operator, Status};
use gpsort_sort::perception::BoxError;
use gpsort_sort::{Detection, EpisodeConfig, Perception, run_episode};

use super::sort::Args;
use gpsort_compose::study;
use gpsort_live::camera::{self, Nodes, Source};
use gpsort_live::page::{self, ObjectRow, Page};
use gpsort_live::robot::{InputFrame, Ros2Robot};

/// Run `gpsort sort --live`.
pub fn run(args: Args, live: &str) -> Result<()> {
    let bundle = args.unknown.apply(Bundle::load(&args.model)?)?;
    let classes = bundle.classes().to_vec();
    let goal = match &args.goal {
        Some(text) => Goal::parse(text, &classes).context("--goal")?,
        None => Goal::one_bin_per_class(&classes),
    };
    let mut policy = study::policies(
        &[args.policy.clone().unwrap_or_else(|| "isolate".into())],
        bundle.policy_calibration(args.classifier.into()),
        classes.len(),
    )?
    .remove(0);
    // A real table's goal says where unknown objects go.
    policy.bin_unknown = true;
    let robot = args.robot.is_some();
    let config = LiveConfig {
        // A person may step away; a robot that does not answer in two minutes has a fault.
        answer_timeout: args
            .answer_timeout
            .or(robot.then_some(120.0))
            .map(Duration::from_secs_f64),
        camera_give_up: Duration::from_secs_f64(args.camera_timeout),
        // Ctrl-C ends the run with what was done written out.
        stop: Some(super::ctrl_c()),
        ..LiveConfig::default()
    };
    let stop = config.stop;
    let page = Arc::new(Page::start(&args.page, goal.to_string())?);
    eprintln!("gpsort sort: operator page at http://{}/", page.addr());
    eprintln!(
        "gpsort sort: goal \"{goal}\", policy {}, classifier {}, seed {}",
        policy.kind, args.classifier, args.demo.seed
    );
    let describer = bundle.describer();
    let model = bundle.classifier(args.classifier.into());
    let run = Run {
        args: &args,
        page: page.clone(),
        classes: &classes,
        goal,
        config,
        policy,
        pipeline: study::pipeline(&describer, model),
    };
    let source = Source::of(live);
    let nodes = Nodes::start(&source, robot, "gpsort_sort")?;
    let frame: InputFrame = Arc::new(Mutex::new(None));
    let hand = match &nodes.ros2 {
        Some(node) if robot => Hand::Robot(Box::new(Ros2Robot::new(
            node,
            frame.clone(),
            page.clone(),
            stop,
        )?)),
        _ => Hand::Person(page.operator(stop)),
    };
    let camera = camera::open(&source, &nodes, &args.scene_input.options(), frame.clone())?;
    let result = run.go(camera, hand);
    page.linger(Duration::from_secs_f64(args.linger));
    drop(page);
    result
}

enum Hand<'n> {
    /// A person at the page.
    Person(page::PageOperator),
    /// A robot over ROS 2 (the page follows).
    Robot(Box<Ros2Robot<'n>>),
}

impl Operator for Hand<'_> {
    fn status(&mut self, status: &Status) {
        match self {
            Hand::Person(p) => p.status(status),
            Hand::Robot(r) => r.status(status),
        }
    }

    fn instruct(
        &mut self,
        instruction: &Instruction,
        timeout: Option<Duration>,
    ) -> Result<Option<Answer>, BoxError> {
        match self {
            Hand::Person(p) => p.instruct(instruction, timeout),
            Hand::Robot(r) => r.instruct(instruction, timeout),
        }
    }
}

/// The latest observation, for the pictures.
#[derive(Default)]
struct LastView {
    cloud: Option<Cloud>,
    table: Vec<u32>,
    detections: Vec<Detection>,
}

/// What one run shares.
struct Run<'a, C: ViewClassifier> {
    args: &'a Args,
    page: Arc<Page>,
    classes: &'a [String],
    goal: Goal,
    config: LiveConfig,
    policy: gpsort_sort::Policy,
    pipeline: Pipeline<C>,
}

impl<C: ViewClassifier> Run<'_, C> {
    fn go(self, camera: impl Camera, hand: impl Operator) -> Result<()> {
        let out = &self.args.out;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let last = Arc::new(Mutex::new(LastView::default()));
        let palette = ClassPalette::new(self.classes);
        let segment_params = self.pipeline.segment.clone();
        let screen =
            Box::new(
                move |cloud: &Cloud| match gpsort_segment::segment(cloud, &segment_params) {
                    Ok(_) => Ok(()),
                    Err(e) => Err(e.to_string()),
                },
            );
        let operator = Showing {
            inner: hand,
            page: self.page.clone(),
            last: last.clone(),
            palette: palette.clone(),
            classes: self.classes.to_vec(),
            out: out.clone(),
        };
        let mut table = LiveTable::new(camera, operator, self.goal.clone(), self.config, screen);
        let mut perception = Watching {
            pipeline: self.pipeline,
            last,
            page: self.page.clone(),
            palette,
            classes: self.classes.to_vec(),
        };
        let episode = run_episode(
            &mut table,
            &mut perception,
            &self.policy,
            &EpisodeConfig {
                seed: self.args.demo.seed,
                actions_per_object: self.args.actions_per_object,
                ..EpisodeConfig::default()
            },
        );
        let episode = match episode {
            Ok(e) => e,
            Err(e) => {
                // What was done before the fault is still worth keeping.
                let summary = table.summary(None);
                super::write_json(&out.join("summary.json"), &summary)?;
                self.page.finish(serde_json::to_value(&summary)?);
                return Err(anyhow!("the sorting loop stopped: {e}"));
            }
        };
        super::write_json(&out.join("episode.json"), &episode)?;
        let summary = table.summary(Some(&episode));
        super::write_json(&out.join("summary.json"), &summary)?;
        self.page.finish(serde_json::to_value(&summary)?);
        println!("{}", summary.text);
        eprintln!(
            "wrote {}, {} and {} pictures",
            out.join("episode.json").display(),
            out.join("summary.json").display(),
            summary.instructions.len()
        );
        Ok(())
    }
}

/// Perception that also shows every observation on the page.
struct Watching<C: ViewClassifier> {
    pipeline: Pipeline<C>,
    last: Arc<Mutex<LastView>>,
    page: Arc<Page>,
    palette: ClassPalette,
    classes: Vec<String>,
}

impl<C: ViewClassifier> Perception for Watching<C> {
    fn classes(&self) -> &[String] {
        self.pipeline.classes()
    }

    fn perceive(&mut self, cloud: &Cloud) -> Result<Vec<Detection>, BoxError> {
        let (table, detections) = self.pipeline.perceive_scene(cloud)?;
        let rows = ObjectRow::all(&detections, &self.classes);
        if let Some(png) = picture(
            cloud,
            &table,
            &detections,
            None,
            &self.palette,
            &self.classes,
        ) {
            self.page.show_view(png, rows);
        }
        *self.last.lock().expect("view lock") = LastView {
            cloud: Some(cloud.clone()),
            table,
            detections: detections.clone(),
        };
        Ok(detections)
    }

    fn merge(&mut self, cloud: &Cloud, parts: &[Detection]) -> Result<Option<Detection>, BoxError> {
        self.pipeline.merge(cloud, parts)
    }
}

/// The page's operator, showing the object an instruction is about and keeping a picture of
/// each instruction.
struct Showing<O> {
    inner: O,
    page: Arc<Page>,
    last: Arc<Mutex<LastView>>,
    palette: ClassPalette,
    classes: Vec<String>,
    out: std::path::PathBuf,
}

impl<O: Operator> Operator for Showing<O> {
    fn status(&mut self, status: &Status) {
        self.inner.status(status);
    }

    fn instruct(
        &mut self,
        instruction: &Instruction,
        timeout: Option<Duration>,
    ) -> Result<Option<Answer>, BoxError> {
        let png = {
            let last = self.last.lock().expect("view lock");
            last.cloud.as_ref().and_then(|cloud| {
                picture(
                    cloud,
                    &last.table,
                    &last.detections,
                    Some(instruction),
                    &self.palette,
                    &self.classes,
                )
                .map(|png| (png, ObjectRow::all(&last.detections, &self.classes)))
            })
        };
        if let Some((png, rows)) = png {
            let path = self
                .out
                .join(format!("instruction{:03}.png", instruction.id));
            gpsort_atomic::write(&path, &png).map_err(|e| format!("{}: {e}", path.display()))?;
            self.page.show_view(png, rows);
        }
        self.inner.instruct(instruction, timeout)
    }
}
