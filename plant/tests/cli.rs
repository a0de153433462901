use std::process::Command;

#[test]
fn bad_arguments_are_one_clear_line() {
    for (args, needle) in [
        (vec!["sim", "--payload", "-1"], "payload_kg = -1"),
        // The start payload is held to ATTACH_PAYLOAD's limit.
        (
            vec!["sim", "--payload", "1e9"],
            "--payload: payload_kg = 1000000000 is out of range: at most 2 kg",
        ),
        (vec!["sim", "--payload", "inf"], "payload_kg = inf"),
        (
            vec!["sim", "--model-error", "-2"],
            "model_error_fraction = -2",
        ),
        (vec!["sim", "--q0", "3,0,0"], "q1 = 171.9 deg"),
        (vec!["sim", "--prefix", "a b"], "'a b'"),
        (vec!["sim", "--clock", "sundial"], "sundial"),
        (vec!["sim", "--substeps", "0"], "substeps = 0"),
        (
            vec!["sim", "--core", "100000"],
            "--core 100000 does not exist",
        ),
        (vec!["sim", "--priority", "0"], "0 is not in 1..=99"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_steady-plant"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: '{err}' lacks '{needle}'");
    }
}
