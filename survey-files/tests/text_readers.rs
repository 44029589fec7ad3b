//! TopoDroid CSV and PocketTopo text, and what every reader shares: an
//! inclination beyond ±90° read as the direction it describes in every
//! format, a number that is not finite refused, a TopoDroid file with no
//! shot row refused.

use std::path::Path;

use survey_files::pmls::parse_pmls_trip;
use survey_files::pockettopo::parse_pockettopo_txt;
use survey_files::topodroid::parse_topodroid_csv;
use survey_files::{Survey, read_survey};

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

/// The unit vector (east, north, up) of a reading, by the textbook
/// formula: what the angles as written describe.
fn direction(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let (a, i) = (azimuth_deg.to_radians(), inclination_deg.to_radians());
    [i.cos() * a.sin(), i.cos() * a.cos(), i.sin()]
}

/// Inclinations written beyond ±90° (as at azimuth 10°), each with the
/// reading it describes worked out by hand.
const BEYOND: [(&str, f64, f64); 5] = [
    ("-179.69", 190.0, -0.31),
    ("95", 190.0, 85.0),
    ("-90.0001", 190.0, -89.9999),
    ("180", 190.0, 0.0),
    ("450", 10.0, 90.0),
];

fn assert_folded(s: &Survey, file: &str, first_line: usize) {
    assert_eq!(s.shots.len(), BEYOND.len() + 1, "every row read");
    assert_eq!(s.folded.len(), BEYOND.len(), "{:?}", s.folded);
    for (k, (written, az, inc)) in BEYOND.iter().enumerate() {
        let shot = &s.shots[k + 1].1;
        let f = &s.folded[k];
        assert_eq!((f.shot, f.line), (k + 1, first_line + k), "{f:?}");
        assert!(f.path.ends_with(file), "{f:?}");
        assert_eq!(f.inclination_written_deg, written.parse::<f64>().unwrap());
        assert_eq!(f.azimuth_written_deg, 10.0);
        // Exactly the folded angles a surveyor writes (no -0.31000000000000227).
        assert_eq!(
            (shot.azimuth_deg, shot.inclination_deg),
            (*az, *inc),
            "{written}: read as {shot:?}"
        );
        // The same direction as the angles written.
        let (got, want) = (
            direction(shot.azimuth_deg, shot.inclination_deg),
            direction(10.0, written.parse().unwrap()),
        );
        for c in 0..3 {
            assert!(
                (got[c] - want[c]).abs() < 1e-10,
                "{written}: {got:?} vs {want:?}"
            );
        }
        // The line as written is kept.
        assert!(
            s.sources[k + 1].text.contains(written),
            "{:?}",
            s.sources[k + 1]
        );
        assert!(
            f.to_string().starts_with(&format!(
                "{file}:{}: inclination {}° is beyond ±90°: read as the direction it describes",
                first_line + k,
                written.parse::<f64>().unwrap()
            )),
            "{f}"
        );
    }
    // A row within ±90° is read as written.
    assert_eq!(
        (s.shots[0].1.azimuth_deg, s.shots[0].1.inclination_deg),
        (10.0, -90.0)
    );
}

#[test]
fn every_reader_reads_an_inclination_beyond_90_as_the_direction_it_describes() {
    let p = Path::new("t.csv");
    let mut pmls = String::from("1|1|0|1|2.0|10|-90\n");
    let mut td = String::from("# name: t\n0,1,2.0,10,-90\n");
    let mut pt = String::from("TRIP\nDATE 2020-01-01\nDATA\n0\t1\t10\t-90\t2.0\t>\n");
    for (k, (written, _, _)) in BEYOND.iter().enumerate() {
        pmls.push_str(&format!("1|{}|1||1.5|10|{written}\n", k + 2));
        td.push_str(&format!("1,-,1.5,10,{written}\n"));
        pt.push_str(&format!("1\t\t10\t{written}\t1.5\t>\n"));
    }
    assert_folded(&parse_pmls_trip(p, &pmls).unwrap(), "t.csv", 2);
    assert_folded(&parse_topodroid_csv(p, &td).unwrap(), "t.csv", 3);
    let pt_path = Path::new("t.txt");
    assert_folded(&parse_pockettopo_txt(pt_path, &pt).unwrap(), "t.txt", 5);
    // Not a number stays an error.
    let e = parse_pmls_trip(p, "1|1|0|1|2.0|10|-inf\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("t.csv:1: inclination \"-inf\" is not finite"),
        "{e}"
    );
    let e = parse_topodroid_csv(p, "0,1,2.0,10,NaN\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("t.csv:1: clino \"NaN\" is not finite"),
        "{e}"
    );
}

#[test]
fn a_topodroid_csv_with_no_shot_row_is_an_error() {
    let p = Path::new("empty.csv");
    for (text, what) in [
        ("", "empty file"),
        ("\n\n", "empty file"),
        (
            "# name: x\n# date: 2024.01.01\n# from, to, tape, compass, clino\n",
            "only header lines",
        ),
    ] {
        let e = parse_topodroid_csv(p, text).unwrap_err();
        assert_eq!(e.line, 0);
        assert_eq!(
            e.to_string(),
            format!(
                "empty.csv: {what}, no shot rows: a TopoDroid CSV export of a trip has at least one"
            )
        );
    }
}

#[test]
fn topodroid_csv_reads_every_row() {
    let p = testdata("topodroid-csv/plomplom.csv");
    let s = read_survey(&p).unwrap();
    assert!(s.shots.len() > 700);
    let first = &s.shots[0].1;
    assert_eq!(first.from, "Plm0");
    assert_eq!(first.to, None);
    assert_eq!(first.distance_m, 0.19);
    assert!(s.shots.iter().any(|(_, x)| x.to.as_deref() == Some("Plm1")));
}

#[test]
fn an_error_says_what_kind_of_fault_and_where() {
    use survey_files::ErrorKind;
    let dir = std::env::temp_dir().join(format!("hedgehog-survey-kinds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // No such file: the whole file, unreadable.
    let e = read_survey(&dir.join("gone.csv")).unwrap_err();
    assert_eq!((e.kind, e.line), (ErrorKind::Unreadable, 0), "{e}");
    assert!(e.to_string().contains("gone.csv: cannot read"), "{e}");
    // A byte that is not UTF-8 on line 2.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, b"0,1,2.0,10,5\n1,-,1.\xff,20,5\n").unwrap();
    let e = read_survey(&bad).unwrap_err();
    assert_eq!((e.kind, e.line), (ErrorKind::NotText, 2), "{e}");
    assert_eq!(
        e.to_string(),
        format!("{}:2: not valid UTF-8", bad.display())
    );
    // A Polygon file with a byte order mark and bad UTF-8 after it.
    let e = survey_files::polygon::parse_polygon(
        Path::new("x.cave"),
        b"\xEF\xBB\xBFPOLYGON\r\n\xc3(\r\n",
    )
    .unwrap_err();
    assert_eq!((e.kind, e.line), (ErrorKind::NotText, 2), "{e}");
    // A row that does not read.
    std::fs::write(&bad, "0,1,2.0,10,5\n1,-,-1.0,20,5\n").unwrap();
    let e = read_survey(&bad).unwrap_err();
    assert_eq!((e.kind, e.line), (ErrorKind::Malformed, 2), "{e}");
    assert!(e.message.contains("negative distance -1"), "{e}");
}
