//! The benchmarks' command line, one parser for all of them: `--json` (one JSON object on
//! one line instead of pretty-printed), `--quick` (smaller default sizes, for a smoke run),
//! the switches and `--KEY VALUE` options each benchmark declares, and the `--bench` that
//! `cargo bench` appends, accepted and ignored. Anything else, a repeated option or a value
//! that does not parse is refused: exit status 2 and one line on standard error naming it.

use std::str::FromStr;

/// The parsed command line of one benchmark.
#[derive(Debug)]
pub struct Args {
    bench: String,
    json: bool,
    quick: bool,
    switches: Vec<String>,
    values: Vec<(String, String)>,
}

impl Args {
    /// This process's arguments for the benchmark `bench`, which takes the switches
    /// `switches` and the options `keys` (each followed by a value), both spelled with
    /// their leading `--`. Bad arguments: one line on standard error, exit status 2.
    pub fn from_env(bench: &str, switches: &[&str], keys: &[&str]) -> Self {
        Self::parse(bench, switches, keys, std::env::args().skip(1))
            .unwrap_or_else(|message| refuse(bench, &message))
    }

    /// `arguments` (without the program name) for the benchmark `bench`: the message
    /// names the first bad argument. O(arguments x declared names).
    pub fn parse(
        bench: &str,
        switches: &[&str],
        keys: &[&str],
        arguments: impl IntoIterator<Item = String>,
    ) -> Result<Self, String> {
        let mut args = Self {
            bench: bench.to_string(),
            json: false,
            quick: false,
            switches: Vec::new(),
            values: Vec::new(),
        };
        let mut arguments = arguments.into_iter();
        while let Some(argument) = arguments.next() {
            match argument.as_str() {
                "--json" => args.json = true,
                "--quick" => args.quick = true,
                // `cargo bench` asks a harness-less target to benchmark with this flag.
                "--bench" => {}
                name if switches.contains(&name) => {
                    if !args.switches.iter().any(|s| s == name) {
                        args.switches.push(argument);
                    }
                }
                name if keys.contains(&name) => {
                    if args.values.iter().any(|(k, _)| k == name) {
                        return Err(format!("{name} is given twice"));
                    }
                    let Some(value) = arguments.next() else {
                        return Err(format!("{name} needs a value"));
                    };
                    args.values.push((argument, value));
                }
                _ => {
                    let mut takes = vec!["--json".to_string(), "--quick".to_string()];
                    takes.extend(switches.iter().map(|s| s.to_string()));
                    takes.extend(keys.iter().map(|k| format!("{k} VALUE")));
                    return Err(format!(
                        "unknown argument `{argument}` (takes {})",
                        takes.join(", ")
                    ));
                }
            }
        }
        Ok(args)
    }

    /// Whether `--json` was given.
    pub fn json(&self) -> bool {
        self.json
    }

    /// Whether `--quick` was given.
    pub fn quick(&self) -> bool {
        self.quick
    }

    /// `full`, or `quick` when `--quick` was given: a default size.
    pub fn size<T>(&self, full: T, quick: T) -> T {
        if self.quick { quick } else { full }
    }

    /// Whether the switch `name` was given.
    pub fn has(&self, name: &str) -> bool {
        self.switches.iter().any(|s| s == name)
    }

    /// The text given after `key`, if any.
    pub fn text(&self, key: &str) -> Option<&str> {
        self.values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The value given after `key` parsed as a `T`, `None` when `key` was not given, or a
    /// message naming `key` and the value when it does not parse.
    pub fn try_value<T: FromStr>(&self, key: &str) -> Result<Option<T>, String> {
        match self.text(key) {
            None => Ok(None),
            Some(text) => text
                .parse()
                .map(Some)
                .map_err(|_| format!("{key}: `{text}` is not a valid value")),
        }
    }

    /// The value given after `key`, or `default` when it was not given. A value that does
    /// not parse: one line on standard error, exit status 2.
    pub fn value<T: FromStr>(&self, key: &str, default: T) -> T {
        match self.try_value(key) {
            Ok(value) => value.unwrap_or(default),
            Err(message) => refuse(&self.bench, &message),
        }
    }

    /// Prints the benchmark's one JSON object: on one line with `--json`, pretty-printed
    /// otherwise.
    pub fn print(&self, out: &serde_json::Value) {
        if self.json {
            println!("{out}");
        } else {
            println!(
                "{}",
                serde_json::to_string_pretty(out).expect("a JSON value prints")
            );
        }
    }
}

/// Bad arguments: the message on one line of standard error, exit status 2.
pub fn refuse(bench: &str, message: &str) -> ! {
    eprintln!("{bench}: {message}");
    std::process::exit(2)
}
