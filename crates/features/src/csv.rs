//! The descriptor CSV of `gpsort features fpfh`: a header `index,f0,…,f32`, then one line per
//! described point — its index in the cloud and its 33 histogram values — read back by
//! `gpsort codebook build` and by anyone comparing with PCL's output.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::fpfh::{Descriptors, FPFH_LEN};

/// The header line.
pub fn header() -> String {
    let cols: Vec<String> = (0..FPFH_LEN).map(|i| format!("f{i}")).collect();
    format!("index,{}", cols.join(","))
}

/// Write the valid descriptors of `d` to `path`, atomically.
pub fn write(path: &Path, d: &Descriptors) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let mut file = gpsort_atomic::AtomicFile::create(path).map_err(io)?;
    {
        let mut w = std::io::BufWriter::new(file.file());
        writeln!(w, "{}", header()).map_err(io)?;
        for (i, (v, ok)) in d.values.iter().zip(&d.valid).enumerate() {
            if *ok {
                write!(w, "{i}").map_err(io)?;
                for x in v {
                    write!(w, ",{x}").map_err(io)?;
                }
                writeln!(w).map_err(io)?;
            }
        }
        w.flush().map_err(io)?;
    }
    file.commit().map_err(io)
}

/// Read a descriptor CSV into row-major values, [`FPFH_LEN`] per row (the index column is
/// dropped; the header and blank lines are skipped).
pub fn read(path: &Path) -> Result<Vec<f32>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let bad = |line: usize, why: String| Error::Csv {
        path: path.to_owned(),
        line,
        why,
    };
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if (n == 0 && line.starts_with("index")) || line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != FPFH_LEN + 1 {
            return Err(bad(
                n + 1,
                format!(
                    "expected index and {FPFH_LEN} values, found {} fields",
                    fields.len()
                ),
            ));
        }
        for f in &fields[1..] {
            let v: f32 = f
                .trim()
                .parse()
                .map_err(|_| bad(n + 1, format!("{f:?} is not a number")))?;
            if !v.is_finite() {
                return Err(bad(n + 1, format!("non-finite value {f}")));
            }
            out.push(v);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fpfh::FpfhReport;

    #[test]
    fn valid_descriptors_round_trip_and_a_bad_line_is_named() {
        let mut a = [0.0f32; FPFH_LEN];
        a[0] = 1.5;
        a[32] = -0.25;
        let b = [2.0f32; FPFH_LEN];
        let d = Descriptors {
            values: vec![a, [9.0; FPFH_LEN], b],
            valid: vec![true, false, true],
            report: FpfhReport::default(),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.csv");
        write(&path, &d).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with(&header()));
        assert!(text.lines().nth(2).unwrap().starts_with("2,"));
        let rows = read(&path).unwrap();
        assert_eq!(rows, [a.to_vec(), b.to_vec()].concat());
        std::fs::write(&path, format!("{}\n0,1,2\n", header())).unwrap();
        let err = read(&path).unwrap_err().to_string();
        assert!(err.contains("d.csv:2") && err.contains("3 fields"), "{err}");
        let nan = format!("{}\n0{}\n", header(), ",NaN".repeat(FPFH_LEN));
        std::fs::write(&path, nan).unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("non-finite"));
    }
}
