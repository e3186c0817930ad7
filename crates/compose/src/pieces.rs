//! What the classifier says about the segments of a labelled scene that are not whole objects.
//!
//! Segmentation scores (`gpsort_segment::eval`) say how well segments match true objects;
//! they do not say what happens to the segments that match none. A piece of an object, or a
//! patch of background, given a class at 0.99 is the failure a user sees. Each detection of a
//! scene is put, by the truth of its points, into one of three kinds —
//!
//! - *whole*: most of its points are one true object's, and it holds more of that object than
//!   any other detection does;
//! - *piece*: most of its points are a true object's that another detection holds more of;
//! - *background*: most of its points are of no true object —
//!
//! and counted by what it was called: a class, unknown, or nothing (a fragment, not
//! described). `gpsort eval segmentation --model` reports these per scene.
//!
//! Where the true objects also have categories ([`TrueCategories`], a TSV file: the mOSD
//! scenes' are `data/mosd/categories.tsv`), each object's whole detection is judged against its
//! category ([`recognise`]): an object of a class of the model should be called that class, an
//! object of no class "unknown" — recognition measured on real clutter, where objects touch,
//! stand on each other and hide each other.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gpsort_segment::eval::Truth;
use gpsort_sort::belief::UNKNOWN;
use gpsort_sort::perception::Detection;
use serde::Serialize;

/// What a detection is, by the truth of its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The detection of a true object (the one holding most of it).
    Whole,
    /// Another detection mostly of a true object.
    Piece,
    /// Mostly of no true object.
    Background,
}

/// How many detections of one kind were called what.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Called {
    /// Given a class.
    pub class: usize,
    /// Called unknown.
    pub unknown: usize,
    /// Not described (fragments): no class.
    pub fragment: usize,
}

impl Called {
    fn add(&mut self, d: &Detection) {
        if d.belief.views == 0 {
            self.fragment += 1;
        } else if d.belief.is_unknown() {
            self.unknown += 1;
        } else {
            self.class += 1;
        }
    }

    fn merge(&mut self, o: &Called) {
        self.class += o.class;
        self.unknown += o.unknown;
        self.fragment += o.fragment;
    }
}

/// The detections of one or more scenes, by kind and by what they were called.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Pieces {
    /// Scenes counted.
    pub scenes: usize,
    /// True objects in them.
    pub true_objects: usize,
    /// Detections of a true object.
    pub whole: Called,
    /// Other detections mostly of a true object.
    pub pieces: Called,
    /// Detections mostly of no true object.
    pub background: Called,
}

impl Pieces {
    /// Add another scene's (or set's) counts.
    pub fn merge(&mut self, o: &Pieces) {
        self.scenes += o.scenes;
        self.true_objects += o.true_objects;
        self.whole.merge(&o.whole);
        self.pieces.merge(&o.pieces);
        self.background.merge(&o.background);
    }

    /// Pieces and background segments given a class, per scene.
    pub fn with_a_class_per_scene(&self) -> f64 {
        (self.pieces.class + self.background.class) as f64 / self.scenes.max(1) as f64
    }
}

/// The category of each true object of labelled scenes, by scene file name and object id.
///
/// Read from a tab-separated file whose first line is the header `scene object category`
/// (more columns, such as a note, may follow and are ignored); `#` starts a comment line.
/// `scene` is a scene's file name (`learn33.pcd`), `object` the true object's id (the mOSD
/// label / 10), `category` a class name or any other name for an object of no class.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TrueCategories {
    by_scene: BTreeMap<String, BTreeMap<u32, String>>,
}

/// What is wrong with a categories file.
#[derive(Debug, thiserror::Error)]
pub enum CategoriesError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A line is not what the format says.
    #[error("{}, line {line}: {what}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        what: String,
    },
}

impl TrueCategories {
    /// Read a categories file.
    pub fn read(path: &Path) -> Result<Self, CategoriesError> {
        let text = std::fs::read_to_string(path).map_err(|source| CategoriesError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse the text of a categories file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, CategoriesError> {
        let bad = |line: usize, what: String| CategoriesError::Line {
            path: path.to_owned(),
            line,
            what,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                (
                    i + 1,
                    l.trim_start_matches('\u{feff}').trim_end_matches('\r'),
                )
            })
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        match lines.next() {
            Some((_, head))
                if head
                    .split('\t')
                    .map(str::trim)
                    .take(3)
                    .eq(["scene", "object", "category"]) => {}
            Some((n, head)) => {
                return Err(bad(
                    n,
                    format!("the header must begin `scene<TAB>object<TAB>category`, not `{head}`"),
                ));
            }
            None => return Err(bad(1, "no header and no rows".into())),
        }
        let mut by_scene: BTreeMap<String, BTreeMap<u32, String>> = BTreeMap::new();
        for (n, line) in lines {
            let cols: Vec<&str> = line.split('\t').map(str::trim).collect();
            let [scene, object, category] = match cols[..] {
                [a, b, c, ..] if !a.is_empty() && !c.is_empty() => [a, b, c],
                _ => {
                    return Err(bad(
                        n,
                        "expected scene, object and category, separated by tabs".into(),
                    ));
                }
            };
            let id: u32 = object
                .parse()
                .map_err(|_| bad(n, format!("object id `{object}` is not a whole number")))?;
            let objects = by_scene.entry(scene.to_string()).or_default();
            if objects.insert(id, category.to_string()).is_some() {
                return Err(bad(n, format!("object {id} of {scene} is listed twice")));
            }
        }
        Ok(TrueCategories { by_scene })
    }

    /// Every category the file names, once each, sorted.
    pub fn categories(&self) -> Vec<&str> {
        let mut all: Vec<&str> = self
            .by_scene
            .values()
            .flat_map(|objects| objects.values().map(String::as_str))
            .collect();
        all.sort_unstable();
        all.dedup();
        all
    }

    /// The categories of one scene's objects, by object id; `None` if the file lists none.
    pub fn of_scene(&self, scene: &str) -> Option<&BTreeMap<u32, String>> {
        self.by_scene.get(scene)
    }

    /// The categories of the true objects `truth` holds (decoded by `truth_of`) as this file
    /// gives them for `scene`, with what does not match: ids the file lists that the scene has
    /// no object of, and objects of the scene it gives no category. `None`: the file lists no
    /// object of the scene.
    pub fn labels_of(
        &self,
        scene: &str,
        truth: &[u32],
        truth_of: impl Fn(u32) -> Truth,
    ) -> Option<SceneLabels> {
        let listed = self.of_scene(scene)?;
        let present = true_objects(truth, &truth_of);
        let (categories, absent): (BTreeMap<u32, String>, BTreeMap<u32, String>) = listed
            .iter()
            .map(|(&g, c)| (g, c.clone()))
            .partition(|(g, _)| present.binary_search(g).is_ok());
        Some(SceneLabels {
            unlabelled: present.len() - categories.len(),
            categories,
            absent: absent.into_keys().collect(),
        })
    }
}

/// One scene's categories, matched against its true objects ([`TrueCategories::labels_of`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SceneLabels {
    /// The category of each true object the file names, by id.
    pub categories: BTreeMap<u32, String>,
    /// Ids the file lists that the scene has no object of (left out).
    pub absent: Vec<u32>,
    /// True objects the file gives no category (not judged).
    pub unlabelled: usize,
}

/// The ids of the true objects `truth` holds, ascending.
fn true_objects(truth: &[u32], truth_of: &impl Fn(u32) -> Truth) -> Vec<u32> {
    let mut objects: Vec<u32> = truth
        .iter()
        .filter_map(|&l| match truth_of(l) {
            Truth::Object(g) => Some(g),
            _ => None,
        })
        .collect();
    objects.sort_unstable();
    objects.dedup();
    objects
}

/// What became of the labelled true objects of one kind (of a class of the model, or of none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Calls {
    /// True objects.
    pub objects: usize,
    /// Whole and called their category (only an object of a class can be).
    pub right: usize,
    /// Whole and called a class that is not their category.
    pub wrong: usize,
    /// Whole and called unknown.
    pub unknown: usize,
    /// Mostly in no detection of its own (merged into another's, or lost), or in a fragment
    /// (not described).
    pub missed: usize,
}

impl Calls {
    fn merge(&mut self, o: &Calls) {
        self.objects += o.objects;
        self.right += o.right;
        self.wrong += o.wrong;
        self.unknown += o.unknown;
        self.missed += o.missed;
    }
}

/// One labelled true object and what its whole detection was called.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectCall {
    /// The true object's id.
    pub object: u32,
    /// Its category.
    pub category: String,
    /// A class name, `unknown`, `fragment` (held whole by a detection too small or thin to
    /// describe) or `missed` (held whole by no detection).
    pub called: String,
    /// The most probable class: what it was called, or for an object called unknown the class
    /// it is most like; none for a fragment or a miss.
    pub most_like: Option<String>,
    /// That class's probability; none for a fragment or a miss.
    pub probability: Option<f64>,
    /// The detection's novelty (above 1: unknown), where the model has a novelty figure.
    pub novelty: Option<f64>,
    /// Called what it should be: its category if that is a class, else unknown.
    pub right: bool,
}

impl ObjectCall {
    /// What it was called, in words, as the pictures label objects: "mug 0.93", "unknown (most
    /// like mug 0.61)", "fragment", "missed".
    pub fn in_words(&self) -> String {
        let unknown = self.called == UNKNOWN;
        match (&self.most_like, self.probability) {
            (Some(like), Some(p)) if unknown => {
                format!("{} (most like {like} {p:.2})", self.called)
            }
            (_, Some(p)) if !unknown => format!("{} {p:.2}", self.called),
            _ => self.called.clone(),
        }
    }

    /// The call of an object no described detection holds whole.
    fn empty(object: u32, category: &str, called: &str) -> ObjectCall {
        ObjectCall {
            object,
            category: category.to_string(),
            called: called.to_string(),
            most_like: None,
            probability: None,
            novelty: None,
            right: false,
        }
    }
}

/// Recognition of the labelled objects of one or more scenes. Called right
/// ([`ObjectCall::right`]) are `in_class.right` and `out_of_class.unknown`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Recognition {
    /// Objects whose category is a class of the model.
    pub in_class: Calls,
    /// Objects of no class of the model: should be called unknown.
    pub out_of_class: Calls,
}

impl Recognition {
    /// Add another scene's (or set's) counts.
    pub fn merge(&mut self, o: &Recognition) {
        self.in_class.merge(&o.in_class);
        self.out_of_class.merge(&o.out_of_class);
    }
}

/// Judge each labelled true object of a scene by its whole detection — of the detections
/// mostly of it, the one holding most of it (so an object merged into a neighbour's segment
/// is judged by the part of it segmented apart, if any) —: `categories` by object id,
/// `classes` the model's class names (a category among them is in-class). Returns the counts
/// and one call per labelled object, in id order.
pub fn recognise(
    truth: &[u32],
    truth_of: impl Fn(u32) -> Truth,
    dets: &[Detection],
    categories: &BTreeMap<u32, String>,
    classes: &[String],
) -> (Recognition, Vec<ObjectCall>) {
    let whole_of: BTreeMap<u32, &Detection> = assign(truth, &truth_of, dets)
        .into_iter()
        .zip(dets)
        .filter_map(|((kind, g), d)| (kind == Kind::Whole).then_some((g?, d)))
        .collect();
    let mut r = Recognition::default();
    let mut calls = Vec::with_capacity(categories.len());
    for (&object, category) in categories {
        let in_class = classes.contains(category);
        let tally = if in_class {
            &mut r.in_class
        } else {
            &mut r.out_of_class
        };
        tally.objects += 1;
        let call = match whole_of.get(&object) {
            None => {
                tally.missed += 1;
                ObjectCall::empty(object, category, "missed")
            }
            Some(d) if d.belief.views == 0 => {
                tally.missed += 1;
                ObjectCall::empty(object, category, "fragment")
            }
            Some(d) => {
                let b = &d.belief;
                let called = b.called_name(classes);
                let right = if b.is_unknown() {
                    tally.unknown += 1;
                    !in_class
                } else if called == category {
                    tally.right += 1;
                    true
                } else {
                    tally.wrong += 1;
                    false
                };
                let (best, probability) = b.best();
                ObjectCall {
                    object,
                    category: category.clone(),
                    called: called.to_string(),
                    most_like: classes.get(best).cloned(),
                    probability: Some(probability),
                    novelty: b.novelty,
                    right,
                }
            }
        };
        calls.push(call);
    }
    (r, calls)
}

/// The true object of a point, if any.
fn object(truth: &[u32], truth_of: &impl Fn(u32) -> Truth, i: u32) -> Option<u32> {
    match truth.get(i as usize).map(|&l| truth_of(l)) {
        Some(Truth::Object(g)) => Some(g),
        _ => None,
    }
}

/// Each detection's kind; `truth` holds a label per point of the observed cloud, decoded by
/// `truth_of`.
pub fn kinds(truth: &[u32], truth_of: impl Fn(u32) -> Truth, dets: &[Detection]) -> Vec<Kind> {
    assign(truth, &truth_of, dets)
        .into_iter()
        .map(|(kind, _)| kind)
        .collect()
}

/// Each detection's kind and the true object most of its points belong to (none for
/// background).
fn assign(
    truth: &[u32],
    truth_of: &impl Fn(u32) -> Truth,
    dets: &[Detection],
) -> Vec<(Kind, Option<u32>)> {
    // The true object most of each detection's points belong to (None: background), and how
    // many of its points that is.
    let majority: Vec<Option<(u32, usize)>> = dets
        .iter()
        .map(|d| {
            let mut count: BTreeMap<Option<u32>, usize> = BTreeMap::new();
            for &i in &d.pixels {
                *count.entry(object(truth, truth_of, i)).or_default() += 1;
            }
            let (&g, &n) = count.iter().max_by_key(|&(g, n)| (*n, *g))?;
            g.map(|g| (g, n))
        })
        .collect();
    // Of the detections mostly of one object, the one holding most of it is whole (the first
    // on a tie).
    let mut holder: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    for (k, m) in majority.iter().enumerate() {
        if let Some((g, n)) = *m {
            let e = holder.entry(g).or_insert((k, n));
            if n > e.1 {
                *e = (k, n);
            }
        }
    }
    majority
        .iter()
        .enumerate()
        .map(|(k, m)| match m {
            None => (Kind::Background, None),
            Some((g, _)) if holder[g].0 == k => (Kind::Whole, Some(*g)),
            Some((g, _)) => (Kind::Piece, Some(*g)),
        })
        .collect()
}

/// One scene's counts.
pub fn count(truth: &[u32], truth_of: impl Fn(u32) -> Truth, dets: &[Detection]) -> Pieces {
    let mut p = Pieces {
        scenes: 1,
        true_objects: true_objects(truth, &truth_of).len(),
        ..Pieces::default()
    };
    for (d, kind) in dets.iter().zip(kinds(truth, &truth_of, dets)) {
        match kind {
            Kind::Whole => p.whole.add(d),
            Kind::Piece => p.pieces.add(d),
            Kind::Background => p.background.add(d),
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::Belief;

    /// Label 0 is the table, any other an object of that id.
    fn truth_of(l: u32) -> Truth {
        if l == 0 {
            Truth::Table
        } else {
            Truth::Object(l)
        }
    }

    /// A detection of these points, described (`unknown` or not) or a fragment.
    fn det(pixels: Vec<u32>, said: Option<bool>) -> Detection {
        let mut belief = Belief::uniform(2);
        if let Some(unknown) = said {
            belief.views = 1;
            belief.proba = vec![0.9, 0.1];
            belief.novelty = Some(if unknown { 2.0 } else { 0.5 });
        }
        Detection {
            pixels,
            centroid: [0.0; 3],
            belief,
            clearance: 0.05,
        }
    }

    #[test]
    fn whole_objects_pieces_and_background_are_told_apart_and_counted() {
        // Points 0–9 object 1, 10–14 object 2, 15–19 table (0: no object).
        let truth: Vec<u32> = (0..20)
            .map(|i| {
                if i < 10 {
                    1
                } else if i < 15 {
                    2
                } else {
                    0
                }
            })
            .collect();
        let dets = vec![
            det((0..7).collect(), Some(false)),  // most of object 1: whole
            det(vec![7, 8, 9, 15], Some(false)), // the rest of it: a piece, with a class
            det((10..15).collect(), Some(true)), // object 2, unknown
            det(vec![16, 17, 18, 19, 14], None), // table and a point: background fragment
        ];
        assert_eq!(
            kinds(&truth, truth_of, &dets),
            [Kind::Whole, Kind::Piece, Kind::Whole, Kind::Background]
        );
        let p = count(&truth, truth_of, &dets);
        assert_eq!(p.true_objects, 2);
        assert_eq!((p.whole.class, p.whole.unknown), (1, 1));
        assert_eq!(
            p.pieces,
            Called {
                class: 1,
                unknown: 0,
                fragment: 0
            }
        );
        assert_eq!(
            p.background,
            Called {
                class: 0,
                unknown: 0,
                fragment: 1
            }
        );
        let mut all = p;
        all.merge(&p);
        assert_eq!(all.scenes, 2);
        assert_eq!(all.with_a_class_per_scene(), 1.0);
    }

    #[test]
    fn each_labelled_object_is_judged_by_its_whole_detection() {
        // Objects 1 (points 0–9, a class "a"), 2 (10–14, of no class), 3 (15–17, class "b",
        // only a fragment holds it), 4 (18–19, class "a", held by no detection), table 20–23.
        let truth: Vec<u32> = (0..24)
            .map(|i| match i {
                0..10 => 1,
                10..15 => 2,
                15..18 => 3,
                18..20 => 4,
                _ => 0,
            })
            .collect();
        let dets = vec![
            det((0..7).collect(), Some(false)), // object 1, called class 0 ("a") at 0.9
            det(vec![7, 8, 9], Some(false)),    // a piece of object 1: not judged
            det((10..15).collect(), Some(false)), // object 2 given class "a"
            det(vec![15, 16, 17], None),        // object 3, a fragment
            det(vec![18, 19, 20, 21, 22], None), // mostly table: object 4 held by none
        ];
        let classes = ["a".to_string(), "b".to_string()];
        let categories: BTreeMap<u32, String> = [(1, "a"), (2, "tin"), (3, "b"), (4, "a")]
            .into_iter()
            .map(|(g, c)| (g, c.to_string()))
            .collect();
        let (r, calls) = recognise(&truth, truth_of, &dets, &categories, &classes);
        assert_eq!(
            r.in_class,
            Calls {
                objects: 3,
                right: 1,
                wrong: 0,
                unknown: 0,
                missed: 2
            }
        );
        assert_eq!(
            r.out_of_class,
            Calls {
                objects: 1,
                right: 0,
                wrong: 1,
                unknown: 0,
                missed: 0
            }
        );
        let called: Vec<&str> = calls.iter().map(|c| c.called.as_str()).collect();
        assert_eq!(called, ["a", "a", "fragment", "missed"]);
        assert_eq!(calls[0].probability, Some(0.9));
        assert_eq!(calls[0].novelty, Some(0.5));
        let right: Vec<bool> = calls.iter().map(|c| c.right).collect();
        assert_eq!(right, [true, false, false, false]);

        // The same objects, the first now called unknown and the second a class it is not.
        let mut dets = dets;
        dets[0].belief.novelty = Some(2.0);
        dets[2].belief.proba = vec![0.2, 0.8];
        let (r2, calls) = recognise(&truth, truth_of, &dets, &categories, &classes);
        assert_eq!((r2.in_class.right, r2.in_class.unknown), (0, 1));
        assert_eq!(calls[0].called, "unknown");
        // Called unknown, it still names the class it is most like, with that probability.
        assert_eq!(
            (calls[0].most_like.as_deref(), calls[0].probability),
            (Some("a"), Some(0.9))
        );
        assert_eq!(calls[1].called, "b");
        assert_eq!(calls[1].most_like.as_deref(), Some("b"));
        assert_eq!(calls[0].in_words(), "unknown (most like a 0.90)");
        assert_eq!(calls[1].in_words(), "b 0.80");
        assert_eq!(calls[2].in_words(), "fragment");
        assert_eq!(
            (calls[2].most_like.as_ref(), calls[3].probability),
            (None, None)
        );
        assert!(!calls[0].right && !calls[1].right);
        let mut all = r;
        all.merge(&r2);
        assert_eq!((all.in_class.objects, all.out_of_class.wrong), (6, 2));
    }

    #[test]
    fn a_categories_file_is_read_and_its_faults_named() {
        let path = Path::new("cats.tsv");
        let text = "# mOSD\nscene\tobject\tcategory\tnote\nlearn3.pcd\t2\tbowl\twhite\r\n\nlearn3.pcd\t3\tother\nlearn5.pcd\t2\tmug\n";
        let c = TrueCategories::parse(text, path).unwrap();
        let s3 = c.of_scene("learn3.pcd").unwrap();
        assert_eq!(s3.get(&2).map(String::as_str), Some("bowl"));
        assert_eq!(s3.get(&3).map(String::as_str), Some("other"));
        assert_eq!(c.of_scene("learn5.pcd").unwrap().len(), 1);
        assert!(c.of_scene("learn9.pcd").is_none());
        assert_eq!(c.categories(), ["bowl", "mug", "other"]);

        let fault = |text: &str| TrueCategories::parse(text, path).unwrap_err().to_string();
        assert!(fault("").contains("no header"), "{}", fault(""));
        assert!(fault("a\tb\tc\n").contains("line 1: the header"));
        let head = "scene\tobject\tcategory\n";
        let e = fault(&format!("{head}learn3.pcd\ttwo\tbowl\n"));
        assert!(
            e.starts_with("cats.tsv, line 2:") && e.contains("`two`"),
            "{e}"
        );
        let e = fault(&format!("{head}learn3.pcd\t2\n"));
        assert!(
            e.contains("line 2: expected scene, object and category"),
            "{e}"
        );
        let e = fault(&format!("{head}learn3.pcd\t2\tbowl\nlearn3.pcd\t2\tmug\n"));
        assert!(
            e.contains("line 3: object 2 of learn3.pcd is listed twice"),
            "{e}"
        );
        // A byte-order mark and an indented comment are no fault.
        let bom = "\u{feff}scene\tobject\tcategory\n  # cups\nlearn3.pcd\t2\tmug\n";
        assert_eq!(
            TrueCategories::parse(bom, path)
                .unwrap()
                .of_scene("learn3.pcd")
                .unwrap()
                .len(),
            1
        );
        // Matched against a scene's truth: object 3 listed but absent, object 7 unlabelled.
        let truth = [0, 2, 2, 7];
        let l = c.labels_of("learn3.pcd", &truth, truth_of).unwrap();
        assert_eq!(l.categories.keys().copied().collect::<Vec<_>>(), [2]);
        assert_eq!((l.absent.as_slice(), l.unlabelled), (&[3][..], 1));
        assert!(c.labels_of("learn9.pcd", &truth, truth_of).is_none());
        let e = TrueCategories::read(Path::new("/nonexistent/cats.tsv")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/cats.tsv: "), "{e}");
    }
}
