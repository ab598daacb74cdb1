//! The benchmarks' shared argument parser (`benches/common/args.rs`): what `cargo bench
//! --bench NAME -- ...` hands a benchmark is read, or refused with a message naming it.

#[allow(dead_code)] // `from_env`, `print` and `refuse` act on the process
#[path = "../benches/common/args.rs"]
mod args;

use args::Args;

fn parse(arguments: &[&str]) -> Result<Args, String> {
    Args::parse(
        "bench_test",
        &["--verbose"],
        &["--nodes", "--profile"],
        arguments.iter().map(|a| a.to_string()),
    )
}

#[test]
fn reads_what_cargo_bench_passes() {
    // `cargo bench --bench NAME -- --json --nodes 40000` runs `NAME --json --nodes 40000 --bench`.
    let args = parse(&["--json", "--nodes", "40000", "--bench"]).unwrap();
    assert!(args.json());
    assert!(!args.quick());
    assert!(!args.has("--verbose"));
    assert_eq!(args.value("--nodes", 7usize), 40_000);
    assert_eq!(args.text("--profile"), None);
    assert_eq!(args.value("--profile", "none".to_string()), "none");
}

#[test]
fn nothing_given_means_defaults() {
    let args = parse(&[]).unwrap();
    assert!(!args.json());
    assert_eq!(args.value("--nodes", 200_000usize), 200_000);
    assert_eq!(args.size(200_000, 40_000), 200_000);
}

#[test]
fn quick_chooses_the_small_defaults_and_options_still_win() {
    let args = parse(&["--bench", "--quick", "--verbose", "--profile", "bfs"]).unwrap();
    assert!(args.quick());
    assert!(args.has("--verbose"));
    assert_eq!(args.size(200_000, 40_000), 40_000);
    assert_eq!(args.text("--profile"), Some("bfs"));
    let args = parse(&["--quick", "--nodes", "123"]).unwrap();
    assert_eq!(args.value("--nodes", args.size(200_000, 40_000)), 123);
}

#[test]
fn refuses_unknown_arguments_naming_them() {
    let message = parse(&["--json", "--nodez", "5"]).unwrap_err();
    assert!(message.contains("`--nodez`"), "{message}");
    assert!(message.contains("--nodes VALUE"), "{message}");
    let message = parse(&["filter"]).unwrap_err();
    assert!(message.contains("`filter`"), "{message}");
}

#[test]
fn refuses_an_option_without_its_value() {
    assert_eq!(parse(&["--nodes"]).unwrap_err(), "--nodes needs a value");
}

#[test]
fn refuses_an_option_given_twice() {
    assert_eq!(
        parse(&["--nodes", "1", "--nodes", "2"]).unwrap_err(),
        "--nodes is given twice"
    );
}

#[test]
fn a_value_that_does_not_parse_is_named() {
    let args = parse(&["--nodes", "many"]).unwrap();
    assert_eq!(
        args.try_value::<usize>("--nodes").unwrap_err(),
        "--nodes: `many` is not a valid value"
    );
    assert_eq!(args.try_value::<usize>("--profile"), Ok(None));
    let args = parse(&["--nodes", "-3"]).unwrap();
    assert!(args.try_value::<usize>("--nodes").is_err());
    assert_eq!(args.try_value::<i64>("--nodes"), Ok(Some(-3)));
}
