//! Feature CSV files: a header, then one row per example, `label,f1,…,fd`. Labels are class
//! names or non-negative integers.

use crate::error::{ClassifyError, Result};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Labelled feature vectors read from a CSV file.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Column names after the label column.
    pub feature_names: Vec<String>,
    /// One row per example.
    pub x: Mat<f64>,
    /// The label of each row, as written.
    pub labels: Vec<String>,
}

/// The mapping between class names and class indices.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassMap {
    /// Name of class k.
    pub names: Vec<String>,
}

impl ClassMap {
    /// Classes from labels: integer labels 0..=max keep their value as index; otherwise the
    /// distinct names in sorted order.
    pub fn from_labels(labels: &[String]) -> Self {
        let ints: Option<Vec<usize>> = labels.iter().map(|l| l.trim().parse().ok()).collect();
        match ints {
            Some(v) if !v.is_empty() => {
                let max = *v.iter().max().unwrap_or(&0);
                Self {
                    names: (0..=max).map(|k| k.to_string()).collect(),
                }
            }
            _ => {
                let mut names: Vec<String> = labels.to_vec();
                names.sort();
                names.dedup();
                Self { names }
            }
        }
    }

    /// Index of a label, accepting "3" for class "3".
    pub fn index(&self, label: &str) -> Option<usize> {
        let label = label.trim();
        self.names.iter().position(|n| n == label)
    }

    /// Indices of all labels; the first unknown label is an error naming the file and row.
    pub fn indices(&self, labels: &[String], path: &Path) -> Result<Vec<usize>> {
        labels
            .iter()
            .enumerate()
            .map(|(i, l)| {
                self.index(l).ok_or_else(|| ClassifyError::Csv {
                    path: path.to_path_buf(),
                    line: i as u64 + 2,
                    msg: format!(
                        "label {l:?} is not one of the model's classes {:?}",
                        self.names
                    ),
                })
            })
            .collect()
    }
}

impl Dataset {
    /// Read a feature CSV file.
    pub fn read(path: &Path) -> Result<Self> {
        let err = |line: u64, msg: String| ClassifyError::Csv {
            path: path.to_path_buf(),
            line,
            msg,
        };
        let file = std::fs::File::open(path).map_err(|source| ClassifyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(file);
        let header = rdr.headers().map_err(|e| err(1, e.to_string()))?.clone();
        if header.len() < 2 {
            return Err(err(
                1,
                "header must be `label,f1,...,fd` with at least one feature".into(),
            ));
        }
        let d = header.len() - 1;
        let feature_names = header.iter().skip(1).map(str::to_string).collect();
        let mut labels = Vec::new();
        let mut values = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                err(line, e.to_string())
            })?;
            let line = rec.position().map_or(0, |p| p.line());
            let label = rec.get(0).unwrap_or("").to_string();
            if label.is_empty() {
                return Err(err(line, "empty label".into()));
            }
            for (k, field) in rec.iter().skip(1).enumerate() {
                let v: f64 = field.parse().map_err(|_| {
                    err(
                        line,
                        format!("feature {} ({field:?}) is not a number", k + 1),
                    )
                })?;
                if !v.is_finite() {
                    return Err(err(line, format!("feature {} is not finite", k + 1)));
                }
                values.push(v);
            }
            labels.push(label);
        }
        if labels.is_empty() {
            return Err(err(2, "no examples".into()));
        }
        let n = labels.len();
        let x = Mat::from_fn(n, d, |i, j| values[i * d + j]);
        Ok(Self {
            feature_names,
            x,
            labels,
        })
    }

    /// Write as a feature CSV file (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut out = String::from("label");
        for n in &self.feature_names {
            out.push(',');
            out.push_str(n);
        }
        out.push('\n');
        for i in 0..self.x.nrows() {
            out.push_str(&self.labels[i]);
            for j in 0..self.x.ncols() {
                out.push(',');
                out.push_str(&format!("{}", self.x[(i, j)]));
            }
            out.push('\n');
        }
        crate::model::write_atomic(path, out.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_names_and_integers_and_reports_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        std::fs::write(&p, "label,f1,f2\nmug,1,2\nbowl,3.5,-1e-3\nmug,0,0\n").unwrap();
        let d = Dataset::read(&p).unwrap();
        assert_eq!(d.x.nrows(), 3);
        assert_eq!(d.x[(1, 1)], -1e-3);
        let map = ClassMap::from_labels(&d.labels);
        assert_eq!(map.names, vec!["bowl", "mug"]);
        assert_eq!(map.indices(&d.labels, &p).unwrap(), vec![1, 0, 1]);
        std::fs::write(&p, "label,f1\n2\n").unwrap();
        assert!(Dataset::read(&p).is_err());
        std::fs::write(&p, "label,f1\n2,0.5\n0,x\n").unwrap();
        let e = Dataset::read(&p).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("not a number"), "{e}");
        std::fs::write(&p, "label,f1\n2,0.5\n0,1\n").unwrap();
        let d = Dataset::read(&p).unwrap();
        assert_eq!(ClassMap::from_labels(&d.labels).names, vec!["0", "1", "2"]);
    }
}
