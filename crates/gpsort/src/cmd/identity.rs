//! Which `gpsort demo` run wrote a model: the flags that rebuild its simulated objects, shared
//! by the commands that replay its experiments (`experiment`, `sort`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use gpsort_compose::bundle::Bundle;
use gpsort_compose::study::{ObjectSet, StudyConfig, object_set};

/// The settings of the `gpsort demo` run that wrote a model, which the commands replaying its
/// experiments need to rebuild the same objects (the split into seen and unseen instances).
#[derive(clap::Args, Clone, Debug)]
pub struct DemoIdentity {
    /// The demo's seed (it chose the unseen test objects and the views' noise); scene seeds
    /// derive from it.
    #[arg(long, default_value_t = 2016)]
    pub seed: u64,
    /// The model came from `gpsort demo --quick`.
    #[arg(long)]
    pub quick: bool,
    /// Mesh directory the demo used (default: `./data/meshes`, else the source tree's).
    #[arg(long)]
    pub meshes: Option<PathBuf>,
}

impl DemoIdentity {
    /// The study configuration of that demo run.
    pub fn config(&self) -> StudyConfig {
        StudyConfig::new(
            self.quick,
            self.seed,
            crate::cmd::data::meshes(self.meshes.as_deref()),
        )
    }

    /// The study of that demo run and its objects, refusing settings that rebuild another
    /// split than the one `bundle` (read from `model`) was trained on — its "unseen" test
    /// objects would then include training instances.
    pub fn study_of(&self, bundle: &Bundle, model: &Path) -> Result<(StudyConfig, ObjectSet)> {
        let cfg = self.config();
        let set = object_set(&cfg)?;
        match &bundle.split {
            Some(split) => {
                let known: Vec<String> = set.known.iter().map(|m| m.instance.clone()).collect();
                if let Some(why) =
                    split.mismatch(cfg.seed, cfg.quick, cfg.meshes_label().as_deref(), &known)
                {
                    anyhow::bail!(
                        "{}: this model was trained on another split of the simulated objects: {why}. \
                         Give the demo's settings (--seed {}{}{}) or use the model trained with these",
                        model.display(),
                        split.seed,
                        if split.quick { " --quick" } else { "" },
                        split
                            .meshes
                            .as_deref()
                            .map_or(String::new(), |m| format!(" --meshes {m}"))
                    );
                }
            }
            None => tracing::warn!(
                "{}: the model does not record its training split (written by an older gpsort); \
                 make sure --seed/--quick/--meshes are the demo's",
                model.display()
            ),
        }
        Ok((cfg, set))
    }
}
