//! EMS settings from RON: a bad setting is reported at its own line and column.

use std::path::Path;

use lifedrive_ems::{EmsError, EmsSettings};

#[test]
fn settings_load_and_point_at_a_bad_value() {
    let file = Path::new("ems.ron");
    let ok = EmsSettings::from_ron_str("// defaults\n(\n    em1_step_nm: 2.0,\n)\n", file).unwrap();
    assert_eq!(ok.em1_step_nm, 2.0);
    assert_eq!(
        EmsSettings::from_ron_str("()", file).unwrap(),
        EmsSettings::default()
    );
    let e = EmsSettings::from_ron_str("// c\n(\n    em1_step_nm: -1.0,\n)\n", file).unwrap_err();
    assert!(
        matches!(
            e,
            EmsError::SettingsFile {
                line: 3,
                column: 18,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "ems.ron:3:18: `em1_step_nm` = -1 is invalid: expected finite and > 0"
    );
    // A misspelt setting is an error, not silently the default.
    let e = EmsSettings::from_ron_str("(\n  em1_stp_nm: 2.0)", file).unwrap_err();
    assert!(matches!(e, EmsError::SettingsFile { line: 2, .. }), "{e:?}");
    assert!(e.to_string().contains("em1_stp_nm"), "{e}");
}
