//! Network namespaces joined by veth pairs, for tests across a real kernel network link:
//! [`NetNs`] (made with `ip netns add`, deleted on drop, with its veth ends), [`Link`]
//! (a veth pair between two namespaces or a namespace and the root one, addressed from
//! 10.213.0.0/16), `tc netem` where the kernel has it, and commands run inside with
//! `ip netns exec`. Where namespaces cannot be made (not root, no `ip`), [`NetNs::new`]
//! says why, and the test prints `SKIP: …` and returns.
//!
//! Traffic stays on these links: every address is one this module assigned.

use std::ffi::OsStr;
use std::net::Ipv4Addr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Tells apart the namespaces and links of one process.
static NEXT: AtomicUsize = AtomicUsize::new(0);

/// Why a namespace or link could not be made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetNsError(pub String);

impl std::fmt::Display for NetNsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NetNsError {}

/// Runs `ip ARGS…` (in the root namespace) and returns its standard output.
fn ip(args: &[&str]) -> Result<String, NetNsError> {
    run(Command::new("ip").args(args))
}

fn run(command: &mut Command) -> Result<String, NetNsError> {
    let shown = format!("{command:?}");
    let out = command
        .stdin(Stdio::null())
        .output()
        .map_err(|e| NetNsError(format!("cannot run {shown}: {e}")))?;
    if !out.status.success() {
        return Err(NetNsError(format!(
            "{shown} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// One network namespace, deleted (with the veth ends inside it) when dropped.
#[derive(Debug)]
pub struct NetNs {
    name: String,
}

impl NetNs {
    /// A fresh namespace named `ckcm-PID-N-tag`, its loopback up; an error naming why
    /// when namespaces cannot be made here (the caller prints `SKIP: …`).
    pub fn new(tag: &str) -> Result<NetNs, NetNsError> {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let name = format!("ckcm-{}-{n}-{tag}", std::process::id());
        ip(&["netns", "add", &name]).map_err(|e| {
            NetNsError(format!(
                "network namespaces cannot be made here (root and iproute2's `ip` are needed): {e}"
            ))
        })?;
        let ns = NetNs { name };
        ns.run("ip", &["link", "set", "lo", "up"])?;
        Ok(ns)
    }

    /// Its name (for `ip netns exec`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// `program args…` to be run inside it.
    pub fn exec(&self, program: impl AsRef<OsStr>, args: &[&str]) -> Command {
        let mut command = Command::new("ip");
        command
            .args(["netns", "exec", &self.name])
            .arg(program)
            .args(args);
        command
    }

    /// `command` (its program, arguments, environment and directory) to be run inside it:
    /// `ip netns exec` execs the program, so the child's pid is the program's own.
    pub fn wrap(&self, command: &Command) -> Command {
        let mut inner = Command::new("ip");
        inner
            .args(["netns", "exec", &self.name])
            .arg(command.get_program())
            .args(command.get_args())
            .stdin(Stdio::null());
        for (key, value) in command.get_envs() {
            match value {
                Some(value) => inner.env(key, value),
                None => inner.env_remove(key),
            };
        }
        if let Some(dir) = command.get_current_dir() {
            inner.current_dir(dir);
        }
        inner
    }

    /// Runs `program args…` inside it to the end; its standard output, or why it failed.
    pub fn run(&self, program: &str, args: &[&str]) -> Result<String, NetNsError> {
        run(&mut self.exec(program, args))
    }

    /// Whether this kernel has the `netem` qdisc (tried on this namespace's loopback).
    pub fn has_netem(&self) -> bool {
        let added = self
            .run(
                "tc",
                &["qdisc", "add", "dev", "lo", "root", "netem", "delay", "0ms"],
            )
            .is_ok();
        if added {
            let _ = self.run("tc", &["qdisc", "del", "dev", "lo", "root"]);
        }
        added
    }
}

impl Drop for NetNs {
    fn drop(&mut self) {
        let _ = ip(&["netns", "del", &self.name]);
    }
}

/// Which namespace an end of a link is in: `None` is the root namespace (the test's own).
pub type Side<'a> = Option<&'a NetNs>;

/// One veth pair, a /24 of 10.213.0.0/16: end `a` is .1, end `b` is .2.
#[derive(Debug)]
pub struct Link {
    /// The interface name of end a.
    pub a_dev: String,
    /// The interface name of end b.
    pub b_dev: String,
    /// End a's address.
    pub a_ip: Ipv4Addr,
    /// End b's address.
    pub b_ip: Ipv4Addr,
    /// The root namespace's end, deleted on drop (a namespace's end goes with it).
    root_dev: Option<String>,
    a_ns: Option<String>,
    b_ns: Option<String>,
}

impl Link {
    /// A veth pair between `a` and `b` (at most one of them the root namespace), both ends
    /// up and addressed from a /24 of 10.213.0.0/16 that no route of the root namespace
    /// already covers.
    pub fn new(a: Side<'_>, b: Side<'_>) -> Result<Link, NetNsError> {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let routes = ip(&["-4", "route", "show", "table", "all"])?;
        let net = free_subnet(&routes, std::process::id() as usize + n)
            .ok_or_else(|| NetNsError("no free /24 in 10.213.0.0/16".into()))?;
        // Interface names are at most 15 bytes: "ck" + 6 hex digits of pid/counter + a/b.
        let stem = format!(
            "ck{:06x}",
            (std::process::id() as usize * 64 + n) & 0xFF_FFFF
        );
        let (a_dev, b_dev) = (format!("{stem}a"), format!("{stem}b"));
        ip(&[
            "link", "add", &a_dev, "type", "veth", "peer", "name", &b_dev,
        ])?;
        let root_dev = match (a, b) {
            (None, _) => Some(a_dev.clone()),
            (_, None) => Some(b_dev.clone()),
            _ => None,
        };
        let link = Link {
            a_ip: Ipv4Addr::new(10, 213, net, 1),
            b_ip: Ipv4Addr::new(10, 213, net, 2),
            a_ns: a.map(|ns| ns.name.clone()),
            b_ns: b.map(|ns| ns.name.clone()),
            a_dev,
            b_dev,
            root_dev,
        };
        for (dev, side, addr) in [(&link.a_dev, a, link.a_ip), (&link.b_dev, b, link.b_ip)] {
            let cidr = format!("{addr}/24");
            match side {
                Some(ns) => {
                    ip(&["link", "set", dev, "netns", &ns.name])?;
                    ns.run("ip", &["addr", "add", &cidr, "dev", dev])?;
                    ns.run("ip", &["link", "set", dev, "up"])?;
                }
                None => {
                    ip(&["addr", "add", &cidr, "dev", dev])?;
                    ip(&["link", "set", dev, "up"])?;
                }
            }
        }
        Ok(link)
    }

    /// Impairs what end a (`a == true`) or end b sends with `tc netem`: delay and jitter
    /// in µs, loss in percent.
    pub fn netem(
        &self,
        a: bool,
        delay_us: u32,
        jitter_us: u32,
        loss_pct: f64,
    ) -> Result<(), NetNsError> {
        let (dev, ns) = if a {
            (&self.a_dev, &self.a_ns)
        } else {
            (&self.b_dev, &self.b_ns)
        };
        let (delay, jitter, loss) = (
            format!("{delay_us}us"),
            format!("{jitter_us}us"),
            format!("{loss_pct}%"),
        );
        let args = [
            "qdisc",
            "add",
            "dev",
            dev.as_str(),
            "root",
            "netem",
            "delay",
            &delay,
            &jitter,
            "loss",
            &loss,
        ];
        match ns {
            Some(ns) => run(Command::new("ip")
                .args(["netns", "exec", ns, "tc"])
                .args(args)),
            None => run(Command::new("tc").args(args)),
        }
        .map(|_| ())
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        if let Some(dev) = &self.root_dev {
            let _ = ip(&["link", "del", dev]);
        }
    }
}

/// The first /24 of 10.213.0.0/16, from `start` on, that no route in `routes` (the
/// output of `ip -4 route show table all`) names.
fn free_subnet(routes: &str, start: usize) -> Option<u8> {
    (0..256).map(|i| ((start + i) % 256) as u8).find(|&x| {
        let prefix = format!("10.213.{x}.");
        !routes.contains(&prefix) && !routes.contains("10.213.0.0/16")
    })
}

/// The `ckcm-plant` binary next to `ckcmd` (at test time both are in `target/debug`);
/// panics saying how to build it when it is not there.
pub fn ckcm_plant_next_to(ckcmd: impl AsRef<Path>) -> PathBuf {
    let dir = ckcmd
        .as_ref()
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let plant = dir.join("ckcm-plant");
    assert!(
        plant.is_file(),
        "{} is missing: build it with cargo build -p ckcm-plant-sim --bins",
        plant.display()
    );
    plant
}

#[cfg(test)]
mod tests {
    use super::free_subnet;

    #[test]
    fn a_subnet_named_by_a_route_is_not_chosen() {
        let routes = "default via 192.0.2.1 dev eth0\n10.213.5.0/24 dev x proto kernel\n";
        assert_eq!(free_subnet(routes, 5), Some(6));
        assert_eq!(free_subnet(routes, 4), Some(4));
        assert_eq!(free_subnet("10.213.0.0/16 dev y\n", 0), None);
    }
}
