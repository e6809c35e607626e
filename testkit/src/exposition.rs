//! A reader of the Prometheus text exposition format (0.0.4) for the tests: every sample
//! line as a name, its labels and its value, and each family's `# TYPE`; a line that
//! does not parse is an error naming it.

use std::collections::{BTreeMap, BTreeSet};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// How often [`scrape_until`] scrapes again (the daemon samples once a second).
const SCRAPE_EVERY: Duration = Duration::from_millis(100);

/// One sample line.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Its name (`ckcm_runs_started_total`, `…_bucket`).
    pub name: String,
    /// Its labels.
    pub labels: BTreeMap<String, String>,
    /// Its value.
    pub value: f64,
}

/// A whole exposition.
#[derive(Clone, Debug, Default)]
pub struct Exposition {
    /// Every sample line, in order.
    pub series: Vec<Series>,
    /// Family name → `counter`, `gauge`, `histogram`, ….
    pub types: BTreeMap<String, String>,
}

impl Exposition {
    /// Parses `text`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut out = Exposition::default();
        for (number, line) in text.lines().enumerate() {
            let fail = |why: &str| format!("line {}: {why}: {line:?}", number + 1);
            if line.trim().is_empty() {
                continue;
            }
            if let Some(rest) = line.strip_prefix("# TYPE ") {
                let (name, kind) = rest.split_once(' ').ok_or_else(|| fail("TYPE"))?;
                out.types.insert(name.to_owned(), kind.to_owned());
                continue;
            }
            if line.starts_with('#') {
                continue;
            }
            out.series.push(parse_sample(line).map_err(|e| fail(&e))?);
        }
        Ok(out)
    }

    /// The value of the one series `name` whose labels include `labels`, if exactly one
    /// does.
    pub fn value(&self, name: &str, labels: &[(&str, &str)]) -> Option<f64> {
        let mut matching = self.series.iter().filter(|s| {
            s.name == name
                && labels
                    .iter()
                    .all(|(k, v)| s.labels.get(*k).is_some_and(|have| have == v))
        });
        let first = matching.next()?;
        matching.next().is_none().then_some(first.value)
    }

    /// As [`Exposition::value`], panicking with the series that exist when it is absent.
    pub fn get(&self, name: &str, labels: &[(&str, &str)]) -> f64 {
        self.value(name, labels).unwrap_or_else(|| {
            let like: Vec<String> = self
                .series
                .iter()
                .filter(|s| s.name == name)
                .map(|s| format!("{:?} {}", s.labels, s.value))
                .collect();
            panic!("no single series {name} {labels:?}; there are: {like:#?}")
        })
    }

    /// Every series name.
    pub fn names(&self) -> BTreeSet<&str> {
        self.series.iter().map(|s| s.name.as_str()).collect()
    }

    /// Every series of `name`.
    pub fn all<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Series> + 'a {
        self.series.iter().filter(move |s| s.name == name)
    }
}

/// GET `/metrics` at `addr` (200 with the text format's Content-Type), parsed.
pub async fn scrape(addr: SocketAddr) -> Exposition {
    let response = crate::http::request(addr, "GET", "/metrics", &[])
        .await
        .unwrap_or_else(|e| panic!("scrape {addr}: {e}"));
    assert_eq!(response.status, 200, "scrape: {}", response.text());
    assert_eq!(
        response.header("content-type"),
        Some("text/plain; version=0.0.4; charset=utf-8")
    );
    Exposition::parse(&response.text()).unwrap_or_else(|e| panic!("exposition: {e}"))
}

/// Scrapes `addr` until `done` holds of the exposition, and returns it; panics naming
/// `what` after `within`.
pub async fn scrape_until(
    addr: SocketAddr,
    what: &str,
    within: Duration,
    done: impl Fn(&Exposition) -> bool,
) -> Exposition {
    let deadline = Instant::now() + within;
    loop {
        let exposition = scrape(addr).await;
        if done(&exposition) {
            return exposition;
        }
        assert!(
            Instant::now() < deadline,
            "{what}: not within {within:?}; last exposition:\n{:#?}",
            exposition.series
        );
        tokio::time::sleep(SCRAPE_EVERY).await;
    }
}

fn parse_sample(line: &str) -> Result<Series, String> {
    let name_end = line.find(['{', ' ']).ok_or("no value")?;
    let name = &line[..name_end];
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':')
    {
        return Err(format!("bad name {name:?}"));
    }
    let mut rest = &line[name_end..];
    let mut labels = BTreeMap::new();
    if let Some(inner) = rest.strip_prefix('{') {
        let mut chars = inner.char_indices().peekable();
        loop {
            let Some(&(start, c)) = chars.peek() else {
                return Err("unclosed labels".into());
            };
            if c == '}' {
                rest = &inner[start + 1..];
                break;
            }
            if c == ',' {
                chars.next();
                continue;
            }
            let eq = inner[start..].find('=').ok_or("label without =")? + start;
            let key = inner[start..eq].to_owned();
            while chars.peek().is_some_and(|&(i, _)| i <= eq) {
                chars.next();
            }
            if chars.next().map(|(_, c)| c) != Some('"') {
                return Err(format!("label {key} not quoted"));
            }
            let mut value = String::new();
            loop {
                match chars.next() {
                    Some((_, '"')) => break,
                    Some((_, '\\')) => match chars.next() {
                        Some((_, 'n')) => value.push('\n'),
                        Some((_, other)) => value.push(other),
                        None => return Err("escape at the end".into()),
                    },
                    Some((_, other)) => value.push(other),
                    None => return Err("unclosed label value".into()),
                }
            }
            labels.insert(key, value);
        }
    }
    let value_text = rest.split_whitespace().next().ok_or("no value")?;
    let value = match value_text {
        "+Inf" => f64::INFINITY,
        "-Inf" => f64::NEG_INFINITY,
        "NaN" => f64::NAN,
        v => v.parse().map_err(|e| format!("value {v:?}: {e}"))?,
    };
    Ok(Series {
        name: name.to_owned(),
        labels,
        value,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_types_and_escaped_labels_parse() {
        let text = "# HELP x_total help\n# TYPE x_total counter\nx_total{a=\"1\",b=\"q\\\"uo\\\\te\"} 3\ny 2.5\nz{le=\"+Inf\"} NaN\n";
        let e = Exposition::parse(text).unwrap();
        assert_eq!(e.types["x_total"], "counter");
        assert_eq!(e.get("x_total", &[("a", "1")]), 3.0);
        assert_eq!(e.series[0].labels["b"], "q\"uo\\te");
        assert_eq!(e.get("y", &[]), 2.5);
        assert!(e.get("z", &[("le", "+Inf")]).is_nan());
        assert!(Exposition::parse("bad line here\n").is_err());
        assert!(Exposition::parse("x{a=1} 2\n").is_err());
    }
}
