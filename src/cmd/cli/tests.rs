//! The command line parses as documented.

use clap::Parser;

use super::*;

#[test]
fn negative_mount_error_after_equals_parses() {
    let cli = Cli::try_parse_from([
        "scantwin",
        "simulate",
        "--scene",
        "lab",
        "--out",
        "x",
        "--mount-error=-0.0058,0.0126,0.0355",
    ])
    .unwrap();
    let Command::Simulate(args) = cli.command else {
        panic!("not simulate")
    };
    assert_eq!(args.mount_error, Some([-0.0058, 0.0126, 0.0355]));
}

#[test]
fn negative_mount_error_as_separate_value_parses() {
    let cli = Cli::try_parse_from([
        "scantwin",
        "simulate",
        "--scene",
        "lab",
        "--out",
        "x",
        "--mount-error",
        "-0.1,0,0",
    ])
    .unwrap();
    let Command::Simulate(args) = cli.command else {
        panic!("not simulate")
    };
    assert_eq!(args.mount_error, Some([-0.1, 0.0, 0.0]));
}

#[test]
fn bad_mount_error_is_refused() {
    for bad in ["1,2", "a,b,c", "1,2,nan", "1,2,3,4"] {
        let arg = format!("--mount-error={bad}");
        let result =
            Cli::try_parse_from(["scantwin", "simulate", "--scene", "lab", "--out", "x", &arg]);
        assert!(result.is_err(), "{bad} accepted");
    }
}

#[test]
fn clap_definition_is_consistent() {
    use clap::CommandFactory;
    Cli::command().debug_assert();
}
