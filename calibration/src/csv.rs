//! Reading calibration readings from text: one reading a line,
//! `gx,gy,gz,mx,my,mz` as raw int16 values, `#` starting a comment, blank
//! lines skipped, groups of four in order.
//!
//! It checks each line and names it in its error; it does not check the
//! count or grouping (see [`crate::check_session`]).

use crate::Reading;

/// A line that is not a reading.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {what}")]
pub struct CsvError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

/// Reads every reading of `text`.
pub fn read(text: &str) -> Result<Vec<Reading>, CsvError> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let body = raw.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let fields: Vec<&str> = body.split(',').map(str::trim).collect();
        if fields.len() != 6 {
            return Err(CsvError {
                line,
                what: format!("{} fields, expected 6 (gx,gy,gz,mx,my,mz)", fields.len()),
            });
        }
        let mut v = [0i16; 6];
        for (i, (slot, field)) in v.iter_mut().zip(&fields).enumerate() {
            *slot = field.parse().map_err(|_| CsvError {
                line,
                what: format!(
                    "field {} ({}) is {field:?}, not a whole number from -32768 to 32767",
                    i + 1,
                    ["gx", "gy", "gz", "mx", "my", "mz"][i]
                ),
            })?;
        }
        out.push(Reading {
            g: [v[0], v[1], v[2]],
            m: [v[3], v[4], v[5]],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_and_blank_lines_are_skipped() {
        let r = read("# head\n\n1,2,3,4,5,6 # tail\n -1, -2 ,-3,-4,-5,-6\n").unwrap();
        assert_eq!(
            r,
            vec![
                Reading {
                    g: [1, 2, 3],
                    m: [4, 5, 6]
                },
                Reading {
                    g: [-1, -2, -3],
                    m: [-4, -5, -6]
                }
            ]
        );
    }

    #[test]
    fn non_numeric_field_names_its_line_and_field() {
        let e = read("1,2,3,4,5,6\n1,2,x,4,5,6\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.what.contains("field 3 (gz)"), "{e}");
    }

    #[test]
    fn out_of_range_and_wrong_count_are_errors() {
        assert_eq!(read("1,2,3,4,5,40000").unwrap_err().line, 1);
        let e = read("\n1,2,3,4,5").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.what.contains("5 fields"), "{e}");
    }
}
