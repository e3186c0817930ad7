//! A sorting goal: which classes go to which bin, and what happens to objects the model calls
//! unknown, from a small text form a person can type on a command line.
//!
//! ```text
//! goal  := rule (';' rule)*
//! rule  := names '->' target
//! names := '*' | 'unknown' | class (',' class)*
//! ```
//!
//! A class rule's target is a bin name (any text: `bin 2`, `the blue crate`). `*` stands for
//! every class no other rule names. The `unknown` rule's target is `leave` (the object stays on
//! the table), `ask` (the operator is asked what it is and puts it where it belongs) or a bin
//! name. Without an `unknown` rule unknown objects go to a bin called `unknown`; a class that
//! no rule names (and no `*`) is an error, so that a goal never drops a class silently.
//!
//! `mug,bowl -> bin 2; * -> bin 1; unknown -> ask` puts mugs and bowls in bin 2, every other
//! class in bin 1, and asks about anything unknown.

use std::fmt;

/// What happens to an object the model calls unknown.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UnknownRule {
    /// Leave it on the table.
    Leave,
    /// Ask the operator what it is; they put it where it belongs.
    Ask,
    /// Put it in this bin.
    Bin(String),
}

/// A parsed goal over a model's classes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Goal {
    bins: Vec<String>,
    unknown: UnknownRule,
    classes: Vec<String>,
}

/// Why a goal's text was refused.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum GoalError {
    /// A rule has no `->`.
    #[error("goal rule {rule:?} has no '->' (write e.g. \"mug,bowl -> bin 2\")")]
    NoArrow {
        /// The rule as written.
        rule: String,
    },
    /// A name on the left is not a class of the model.
    #[error("goal names {name:?}, which is not a class of this model (classes: {classes})")]
    UnknownClass {
        /// The name.
        name: String,
        /// The model's classes, comma-separated.
        classes: String,
    },
    /// A class, `*` or `unknown` is given two rules.
    #[error("goal gives {name:?} two rules")]
    Twice {
        /// The name.
        name: String,
    },
    /// A target is empty.
    #[error("goal rule {rule:?} has no bin after '->'")]
    NoTarget {
        /// The rule as written.
        rule: String,
    },
    /// A class has no rule and there is no `*`.
    #[error("goal puts {name:?} nowhere: add \"{name} -> BIN\" or \"* -> BIN\"")]
    Unplaced {
        /// The class.
        name: String,
    },
    /// `leave` or `ask` given for classes (only unknown objects can be left or asked about).
    #[error("goal rule {rule:?}: only 'unknown' can be left or asked about; classes go to bins")]
    NotABin {
        /// The rule as written.
        rule: String,
    },
}

impl Goal {
    /// Every class to a bin named after it, unknown objects to a bin called `unknown`.
    pub fn one_bin_per_class(classes: &[String]) -> Goal {
        Goal {
            bins: classes.iter().map(|c| format!("the {c} bin")).collect(),
            unknown: UnknownRule::Bin("the unknown bin".into()),
            classes: classes.to_vec(),
        }
    }

    /// Parse the text form (see the module documentation) over `classes`.
    pub fn parse(text: &str, classes: &[String]) -> Result<Goal, GoalError> {
        let mut bins: Vec<Option<String>> = vec![None; classes.len()];
        let mut rest: Option<String> = None;
        let mut unknown: Option<UnknownRule> = None;
        for rule in text.split(';').map(str::trim).filter(|r| !r.is_empty()) {
            let (names, target) = rule.split_once("->").ok_or_else(|| GoalError::NoArrow {
                rule: rule.to_string(),
            })?;
            let target = target.trim();
            if target.is_empty() {
                return Err(GoalError::NoTarget {
                    rule: rule.to_string(),
                });
            }
            let names = names.trim();
            if names.eq_ignore_ascii_case("unknown") {
                if unknown.is_some() {
                    return Err(GoalError::Twice {
                        name: "unknown".into(),
                    });
                }
                unknown = Some(match target.to_ascii_lowercase().as_str() {
                    "leave" => UnknownRule::Leave,
                    "ask" => UnknownRule::Ask,
                    _ => UnknownRule::Bin(target.to_string()),
                });
                continue;
            }
            if ["leave", "ask"].contains(&target.to_ascii_lowercase().as_str()) {
                return Err(GoalError::NotABin {
                    rule: rule.to_string(),
                });
            }
            if names == "*" {
                if rest.replace(target.to_string()).is_some() {
                    return Err(GoalError::Twice { name: "*".into() });
                }
                continue;
            }
            for name in names.split(',').map(str::trim) {
                let c = classes
                    .iter()
                    .position(|k| k.eq_ignore_ascii_case(name))
                    .ok_or_else(|| GoalError::UnknownClass {
                        name: name.to_string(),
                        classes: classes.join(", "),
                    })?;
                if bins[c].replace(target.to_string()).is_some() {
                    return Err(GoalError::Twice {
                        name: classes[c].clone(),
                    });
                }
            }
        }
        let bins = bins
            .into_iter()
            .zip(classes)
            .map(|(b, name)| {
                b.or_else(|| rest.clone())
                    .ok_or_else(|| GoalError::Unplaced { name: name.clone() })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Goal {
            bins,
            unknown: unknown.unwrap_or(UnknownRule::Bin("unknown".into())),
            classes: classes.to_vec(),
        })
    }

    /// The bin of class `class`.
    pub fn bin_of(&self, class: usize) -> &str {
        &self.bins[class]
    }

    /// What happens to unknown objects.
    pub fn unknown(&self) -> &UnknownRule {
        &self.unknown
    }

    /// The class names the goal is over.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }
}

/// The goal in its text form, one rule per bin, classes in model order: parsing it again gives
/// the same goal.
impl fmt::Display for Goal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut order: Vec<&str> = Vec::new();
        for b in &self.bins {
            if !order.contains(&b.as_str()) {
                order.push(b);
            }
        }
        let mut rules: Vec<String> = order
            .iter()
            .map(|bin| {
                let names: Vec<&str> = self
                    .classes
                    .iter()
                    .zip(&self.bins)
                    .filter(|(_, b)| b == bin)
                    .map(|(c, _)| c.as_str())
                    .collect();
                format!("{} -> {bin}", names.join(","))
            })
            .collect();
        rules.push(match &self.unknown {
            UnknownRule::Leave => "unknown -> leave".into(),
            UnknownRule::Ask => "unknown -> ask".into(),
            UnknownRule::Bin(b) => format!("unknown -> {b}"),
        });
        write!(f, "{}", rules.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn classes() -> Vec<String> {
        ["bottle", "milk_carton", "bowl", "mug", "juice_box"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn the_issue_example_parses_and_round_trips() {
        let g = Goal::parse("mug,bowl -> bin 2; * -> bin 1; unknown -> ask", &classes()).unwrap();
        assert_eq!(g.bin_of(3), "bin 2");
        assert_eq!(g.bin_of(2), "bin 2");
        assert_eq!(g.bin_of(0), "bin 1");
        assert_eq!(g.bin_of(4), "bin 1");
        assert_eq!(g.unknown(), &UnknownRule::Ask);
        let text = g.to_string();
        assert_eq!(
            text,
            "bottle,milk_carton,juice_box -> bin 1; bowl,mug -> bin 2; unknown -> ask"
        );
        assert_eq!(Goal::parse(&text, &classes()).unwrap(), g);
        let d = Goal::one_bin_per_class(&classes());
        assert_eq!(Goal::parse(&d.to_string(), &classes()).unwrap(), d);
    }

    #[test]
    fn bad_goals_say_what_is_wrong() {
        let c = classes();
        assert!(matches!(
            Goal::parse("mug bin 2", &c),
            Err(GoalError::NoArrow { .. })
        ));
        assert!(matches!(
            Goal::parse("cup -> bin 2; * -> bin 1", &c),
            Err(GoalError::UnknownClass { name, .. }) if name == "cup"
        ));
        assert!(matches!(
            Goal::parse("mug -> 1; mug -> 2; * -> 3", &c),
            Err(GoalError::Twice { .. })
        ));
        assert_eq!(
            Goal::parse("mug -> bin 2", &c),
            Err(GoalError::Unplaced {
                name: "bottle".into()
            })
        );
        assert!(matches!(
            Goal::parse("* -> leave", &c),
            Err(GoalError::NotABin { .. })
        ));
        assert!(matches!(
            Goal::parse("* -> ", &c),
            Err(GoalError::NoTarget { .. })
        ));
        let leave = Goal::parse("* -> b; unknown -> LEAVE", &c).unwrap();
        assert_eq!(leave.unknown(), &UnknownRule::Leave);
        let default_unknown = Goal::parse("* -> b", &c).unwrap();
        assert_eq!(
            default_unknown.unknown(),
            &UnknownRule::Bin("unknown".into())
        );
    }
}
