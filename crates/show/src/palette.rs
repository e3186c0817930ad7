//! Colours: the paper's Figure 2 class colours, confidence shading, and distinct colours for
//! instance ids.
//!
//! Figure 2 of Khan et al. colours juice bottles red, milk cartons green, bowls blue and mugs
//! yellow; juice boxes (not coloured there) get magenta, the colour furthest from those four.
//! Grey means "unknown / unsure", the table is a light warm grey so objects stand out.

use gpsort_cloud::Rgba;

/// Juice bottles (Figure 2).
pub const RED: Rgba = Rgba::rgb(228, 26, 28);
/// Milk cartons (Figure 2).
pub const GREEN: Rgba = Rgba::rgb(30, 168, 56);
/// Bowls (Figure 2).
pub const BLUE: Rgba = Rgba::rgb(31, 90, 230);
/// Mugs (Figure 2).
pub const YELLOW: Rgba = Rgba::rgb(245, 210, 0);
/// Juice boxes (our choice: Figure 2 has none).
pub const MAGENTA: Rgba = Rgba::rgb(212, 45, 212);
/// An object whose class is unknown or unsure.
pub const UNKNOWN: Rgba = Rgba::rgb(128, 128, 128);
/// The table top.
pub const TABLE: Rgba = Rgba::rgb(206, 196, 176);
/// Points that are neither table nor object (floor, walls, clutter) when they have no colour.
pub const UNLABELLED: Rgba = Rgba::rgb(72, 72, 72);
/// Picture background where no point lands.
pub const BACKGROUND: Rgba = Rgba::rgb(255, 255, 255);

/// Distinct, readable colours for instance ids and plot series, in order of use. Grey and
/// beige are left out: they mean "unknown" and "table" here.
const DISTINCT: [Rgba; 16] = [
    Rgba::rgb(230, 25, 75),
    Rgba::rgb(60, 180, 75),
    Rgba::rgb(0, 130, 200),
    Rgba::rgb(255, 225, 25),
    Rgba::rgb(245, 130, 48),
    Rgba::rgb(145, 30, 180),
    Rgba::rgb(70, 240, 240),
    Rgba::rgb(240, 50, 230),
    Rgba::rgb(210, 245, 60),
    Rgba::rgb(250, 190, 212),
    Rgba::rgb(0, 128, 128),
    Rgba::rgb(170, 110, 40),
    Rgba::rgb(128, 0, 0),
    Rgba::rgb(170, 255, 195),
    Rgba::rgb(128, 128, 0),
    Rgba::rgb(0, 0, 128),
];

/// A colour for instance (or series) `id`: the first 16 from a hand-picked distinct set, then
/// hues stepped by the golden angle so neighbours in id stay far apart in hue.
pub fn instance_colour(id: u32) -> Rgba {
    if let Some(c) = DISTINCT.get(id as usize) {
        return *c;
    }
    let k = id as usize - DISTINCT.len();
    let hue = (k as f32 * 137.507_77).rem_euclid(360.0);
    // Alternate value so that hues that come close again still differ in brightness.
    let value = if k.is_multiple_of(2) { 0.92 } else { 0.7 };
    hsv(hue, 0.75, value)
}

/// HSV (hue in degrees, saturation and value in 0..=1) to RGB.
pub fn hsv(hue: f32, saturation: f32, value: f32) -> Rgba {
    let h = hue.rem_euclid(360.0) / 60.0;
    let c = value * saturation;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = value - c;
    let to = |v: f32| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    Rgba::rgb(to(r), to(g), to(b))
}

/// Lighter = less sure: at confidence 1 the colour itself, at 0 three quarters of the way to
/// white (never all the way, so the class stays recognisable). Confidence is clamped to 0..=1;
/// NaN counts as 0.
pub fn shade(colour: Rgba, confidence: f32) -> Rgba {
    let conf = if confidence.is_nan() {
        0.0
    } else {
        confidence.clamp(0.0, 1.0)
    };
    let t = 0.25 + 0.75 * conf;
    let mix = |v: u8| (255.0 - (255.0 - v as f32) * t).round() as u8;
    Rgba {
        r: mix(colour.r),
        g: mix(colour.g),
        b: mix(colour.b),
        a: colour.a,
    }
}

/// Scale a colour's brightness by `factor` (0 black … 1 unchanged), for depth shading.
pub fn darken(colour: Rgba, factor: f32) -> Rgba {
    let f = factor.clamp(0.0, 1.0);
    let mul = |v: u8| (v as f32 * f).round() as u8;
    Rgba {
        r: mul(colour.r),
        g: mul(colour.g),
        b: mul(colour.b),
        a: colour.a,
    }
}

/// Lower-case, spaces and hyphens to underscores, a trailing plural "s" dropped.
fn normalise(name: &str) -> String {
    let mut n: String = name
        .trim()
        .to_lowercase()
        .chars()
        .map(|c| if c == ' ' || c == '-' { '_' } else { c })
        .collect();
    if n.len() > 1 && n.ends_with('s') && !n.ends_with("ss") {
        n.pop();
    }
    n
}

/// One spelling per category: the paper's five categories by `data/`'s directory names,
/// anything else normalised.
fn canonical(name: &str) -> String {
    let n = normalise(name);
    match n.as_str() {
        "bottle" | "juice_bottle" => "bottle".into(),
        "milk_carton" | "milk" | "carton" | "milk_cartoon" => "milk_carton".into(),
        "bowl" => "bowl".into(),
        "mug" | "cup" => "mug".into(),
        "juice_box" | "box" | "drink_box" => "juice_box".into(),
        _ => n,
    }
}

/// The Figure 2 colour for a category name as the data and the paper spell it ("bottle",
/// "juice bottles", "milk_carton", "bowl", "mug", "juice box", …), `None` for others.
pub fn figure2_colour(name: &str) -> Option<Rgba> {
    match canonical(name).as_str() {
        "bottle" => Some(RED),
        "milk_carton" => Some(GREEN),
        "bowl" => Some(BLUE),
        "mug" => Some(YELLOW),
        "juice_box" => Some(MAGENTA),
        _ => None,
    }
}

/// Class names with their colours, plus the colours for table, unknown and unlabelled points.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassPalette {
    names: Vec<String>,
    colours: Vec<Rgba>,
    /// Table points.
    pub table: Rgba,
    /// Unknown or unsure objects.
    pub unknown: Rgba,
    /// Points that are neither table nor object and carry no colour of their own.
    pub unlabelled: Rgba,
    /// Where nothing is drawn.
    pub background: Rgba,
}

impl ClassPalette {
    /// Colours for these classes, in this order (class index = position). Names the paper
    /// coloured get Figure 2's colours; the others get distinct colours not already used.
    pub fn new<S: AsRef<str>>(names: &[S]) -> Self {
        let names: Vec<String> = names.iter().map(|s| s.as_ref().to_owned()).collect();
        let mut colours: Vec<Option<Rgba>> = names.iter().map(|n| figure2_colour(n)).collect();
        let mut next = 0u32;
        for i in 0..colours.len() {
            if colours[i].is_some() {
                continue;
            }
            // Skip palette entries close to a colour another class already has.
            let c = loop {
                let c = instance_colour(next);
                next += 1;
                let clash = colours.iter().flatten().any(|&u| distance(u, c) < 80.0);
                if !clash || next > 10_000 {
                    break c;
                }
            };
            colours[i] = Some(c);
        }
        ClassPalette {
            names,
            colours: colours.into_iter().map(|c| c.unwrap_or(UNKNOWN)).collect(),
            table: TABLE,
            unknown: UNKNOWN,
            unlabelled: UNLABELLED,
            background: BACKGROUND,
        }
    }

    /// The paper's five categories as `data/` names them, in that order:
    /// `bottle` (juice bottles), `juice_box`, `milk_carton`, `bowl`, `mug`.
    pub fn paper() -> Self {
        ClassPalette::new(&["bottle", "juice_box", "milk_carton", "bowl", "mug"])
    }

    /// Number of classes.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when there are no classes.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Class names, by index.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Name of class `index` ("unknown" when out of range).
    pub fn name(&self, index: usize) -> &str {
        self.names.get(index).map_or("unknown", String::as_str)
    }

    /// Colour of class `index` (the unknown colour when out of range).
    pub fn colour(&self, index: usize) -> Rgba {
        self.colours.get(index).copied().unwrap_or(self.unknown)
    }

    /// Index of the class called `name`: exact match first, then any spelling of the same
    /// category ("juice bottles" finds "bottle", "Milk carton" finds "milk_carton").
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name).or_else(|| {
            let want = canonical(name);
            self.names.iter().position(|n| canonical(n) == want)
        })
    }
}

/// Euclidean distance in RGB, 0..≈441.
pub fn distance(a: Rgba, b: Rgba) -> f32 {
    let d = |x: u8, y: u8| (x as f32 - y as f32).powi(2);
    (d(a.r, b.r) + d(a.g, b.g) + d(a.b, b.b)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure2_colours_are_what_the_paper_says() {
        let p = ClassPalette::paper();
        let red = p.colour(p.index_of("juice bottles").unwrap());
        assert!(red.r > 200 && red.g < 60 && red.b < 60);
        let green = p.colour(p.index_of("milk carton").unwrap());
        assert!(green.g > 150 && green.r < 60 && green.b < 80);
        let blue = p.colour(p.index_of("bowls").unwrap());
        assert!(blue.b > 200 && blue.r < 60 && blue.g < 120);
        let yellow = p.colour(p.index_of("mug").unwrap());
        assert!(yellow.r > 200 && yellow.g > 180 && yellow.b < 40);
        let all: Vec<Rgba> = (0..p.len()).map(|i| p.colour(i)).collect();
        for (i, a) in all.iter().enumerate() {
            assert!(distance(*a, UNKNOWN) > 100.0 && distance(*a, TABLE) > 100.0);
            for b in &all[i + 1..] {
                assert!(distance(*a, *b) > 100.0, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn other_classes_get_colours_unlike_the_figure2_ones() {
        let p = ClassPalette::new(&["mug", "shampoo", "can", "bowl"]);
        for i in [1, 2] {
            assert!(distance(p.colour(i), YELLOW) >= 80.0);
            assert!(distance(p.colour(i), BLUE) >= 80.0);
        }
        assert_ne!(p.colour(1), p.colour(2));
        assert_eq!(p.colour(99), UNKNOWN);
    }

    #[test]
    fn less_sure_is_lighter_and_sure_is_the_colour_itself() {
        assert_eq!(shade(RED, 1.0), RED);
        let mut last = -1.0;
        for k in (0..=10).rev() {
            let l = crate::image::luma(shade(BLUE, k as f32 / 10.0));
            assert!(l > last, "lightness must grow as confidence falls");
            last = l;
        }
        assert_ne!(shade(BLUE, 0.0), Rgba::rgb(255, 255, 255));
        assert_eq!(shade(GREEN, f32::NAN), shade(GREEN, 0.0));
    }

    #[test]
    fn instance_colours_are_distinct() {
        let cs: Vec<Rgba> = (0..40).map(instance_colour).collect();
        for i in 0..cs.len() {
            for j in i + 1..cs.len() {
                assert_ne!(cs[i], cs[j], "ids {i} and {j}");
            }
        }
        for i in 0..DISTINCT.len() {
            for j in i + 1..DISTINCT.len() {
                assert!(distance(cs[i], cs[j]) > 55.0, "ids {i} and {j} look alike");
            }
        }
    }

    #[test]
    fn hsv_primaries() {
        assert_eq!(hsv(0.0, 1.0, 1.0), Rgba::rgb(255, 0, 0));
        assert_eq!(hsv(120.0, 1.0, 1.0), Rgba::rgb(0, 255, 0));
        assert_eq!(hsv(240.0, 1.0, 1.0), Rgba::rgb(0, 0, 255));
    }
}
