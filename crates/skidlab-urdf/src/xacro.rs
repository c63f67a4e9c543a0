//! xacro files, as ROS description packages ship their robots (`robot.urdf.xacro`): expanded
//! by the `xacro` program itself (the ROS tool, `pip install xacro`), not by a reimplementation
//! of its macro language, so that a file expands here as it does in ROS.
//!
//! `$(find PKG)` is answered from the packages skidlab finds by the `<name>` of their
//! `package.xml` (in the package folders given, `ROS_PACKAGE_PATH`, and the workspace around
//! the file: the folder above the nearest `package.xml` above it), then from
//! `AMENT_PREFIX_PATH` as ament does. The PyPI `xacro` asks `ament_index_python` for a package's
//! folder, which is not on PyPI; skidlab puts a small module of that name first on
//! `PYTHONPATH` for the one run of xacro ([`AMENT_SHIM`]). ROS 1's xacro asks rospkg, which
//! reads `ROS_PACKAGE_PATH`: the same folders are put there.

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::error::UrdfError;
use crate::xml::MAX_FILE_BYTES;

/// How long xacro may take [s] (a robot with every accessory expands in well under 1 s).
pub const XACRO_TIMEOUT_S: u64 = 60;

/// Environment variable naming the xacro program to run instead of `xacro` on `PATH`.
pub const XACRO_ENV: &str = "SKIDLAB_XACRO";

/// Environment variable through which the packages skidlab found reach [`AMENT_SHIM`] (a JSON
/// object: package name → folder).
const PACKAGES_ENV: &str = "SKIDLAB_XACRO_PACKAGES";

/// Most bytes of xacro's standard error kept in a message.
const MAX_STDERR_BYTES: usize = 4096;

/// `ament_index_python/packages.py` as xacro sees it during a run from skidlab.
pub const AMENT_SHIM: &str = r#""""ament_index_python as skidlab gives it to xacro for $(find PKG).

The packages skidlab found by the <name> of their package.xml come first, then the prefixes of
AMENT_PREFIX_PATH, searched as ament_index_python does.
"""
import json
import os


class PackageNotFoundError(LookupError):
    pass


_FOUND = json.loads(os.environ.get("SKIDLAB_XACRO_PACKAGES", "{}"))


def get_package_prefix(package_name):
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        marker = os.path.join(
            prefix, "share", "ament_index", "resource_index", "packages", package_name
        )
        if prefix and os.path.isfile(marker):
            return prefix
    # skidlab reads this marker from xacro's message and says where it looked.
    raise PackageNotFoundError("%s%s" % ("skidlab-package-not-found:", package_name))


def get_package_share_directory(package_name, print_warning=True):
    if package_name in _FOUND:
        return _FOUND[package_name]
    return os.path.join(get_package_prefix(package_name), "share", package_name)
"#;

/// True if `text` (read from `path`) is a xacro file: its name ends in `.xacro`, or it uses a
/// `xacro:` element. (A declared xacro namespace alone is not enough: plain URDFs, such as the
/// Pioneer 3-AT's, often keep `xmlns:xacro` on their `<robot>`.)
pub fn is_xacro(path: &Path, text: &str) -> bool {
    path.extension().is_some_and(|e| e == "xacro") || has_xacro_element(text)
}

/// True if `text` has a `xacro:` element: an element, not a comment or text (xacro keeps
/// comments, so a URDF it expanded may still show `<!-- <xacro:property .../> -->`). A
/// document that is not well-formed XML counts by the bare text, as before.
fn has_xacro_element(text: &str) -> bool {
    use quick_xml::events::Event;
    if !text.contains("<xacro:") {
        return false;
    }
    let mut reader = quick_xml::Reader::from_str(text);
    loop {
        match reader.read_event() {
            Ok(Event::Start(e) | Event::Empty(e)) if e.name().as_ref().starts_with(b"xacro:") => {
                return true;
            }
            Ok(Event::Eof) => return false,
            Ok(_) => {}
            Err(_) => return true,
        }
    }
}

/// The xacro program skidlab runs: [`XACRO_ENV`] if set, else `xacro` on `PATH`; `None` if
/// there is none.
pub fn program() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(XACRO_ENV).filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("xacro"))
        .find(|p| p.is_file())
}

/// Expands the xacro file `path` with the arguments `args` (`name:=value`), `$(find PKG)`
/// answered from `packages` (name → folder, first wins) and the folders `package_dirs` for
/// ROS 1's rospkg. Returns the URDF text and what xacro said on its standard error (its
/// warnings), one line each.
pub(crate) fn expand(
    path: &Path,
    args: &[(String, String)],
    packages: &[(String, PathBuf)],
    package_dirs: &[PathBuf],
) -> Result<(String, Vec<String>), UrdfError> {
    expand_with(program(), path, args, packages, package_dirs)
}

/// [`expand`] with the xacro program given (`None`: there is none).
pub(crate) fn expand_with(
    program: Option<PathBuf>,
    path: &Path,
    args: &[(String, String)],
    packages: &[(String, PathBuf)],
    package_dirs: &[PathBuf],
) -> Result<(String, Vec<String>), UrdfError> {
    let label = path.display().to_string();
    let fail = |message: String| UrdfError::Xacro {
        path: label.clone(),
        message,
    };
    let Some(program) = program else {
        return Err(fail(format!(
            "this is a xacro file, which skidlab expands with the `xacro` program, and none was \
             found on PATH: install it (`pip install xacro`, or ROS's xacro package) or set \
             {XACRO_ENV} to it; or expand the file yourself (`xacro {label} > robot.urdf`) and \
             give that"
        )));
    };
    let shim = tempfile::Builder::new()
        .prefix("skidlab-xacro-")
        .tempdir()
        .map_err(|e| fail(format!("cannot make a temporary folder for xacro: {e}")))?;
    let module = shim.path().join("ament_index_python");
    std::fs::create_dir(&module)
        .and_then(|()| std::fs::write(module.join("packages.py"), AMENT_SHIM))
        .and_then(|()| {
            std::fs::write(
                module.join("__init__.py"),
                "from .packages import get_package_prefix, get_package_share_directory  # noqa\n",
            )
        })
        .map_err(|e| fail(format!("cannot write xacro's package finder: {e}")))?;
    let mut found = serde_json::Map::new();
    for (name, dir) in packages {
        found
            .entry(name.clone())
            .or_insert_with(|| dir.display().to_string().into());
    }
    let joined = |first: Vec<PathBuf>, var: &str| {
        let rest = std::env::var_os(var)
            .map(|v| std::env::split_paths(&v).collect::<Vec<_>>())
            .unwrap_or_default();
        std::env::join_paths(first.into_iter().chain(rest)).unwrap_or_default()
    };
    let make = |extra: Option<&str>| {
        let mut cmd = Command::new(&program);
        // Its own process group, so that a timeout or a signal stops xacro and anything it
        // started (a wrapper script's children).
        cmd.process_group(0)
            .args(extra)
            .arg(std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()))
            .args(args.iter().map(|(k, v)| format!("{k}:={v}")))
            .env(
                "PYTHONPATH",
                joined(vec![shim.path().to_path_buf()], "PYTHONPATH"),
            )
            .env(
                PACKAGES_ENV,
                serde_json::Value::Object(found.clone()).to_string(),
            )
            .env(
                "ROS_PACKAGE_PATH",
                joined(package_dirs.to_vec(), "ROS_PACKAGE_PATH"),
            );
        cmd
    };
    let (status, stdout, stderr) = run(make(None), &program, &label)?;
    if !status.success() {
        if let Some(pkg) = missing_package(&stderr) {
            let searched = if package_dirs.is_empty() {
                format!(
                    "no folder: neither --package-path (vehicle.package_paths) nor \
                     ROS_PACKAGE_PATH is set, and no package.xml is in the file's folder or the \
                     {} above it",
                    crate::mesh::OWN_PACKAGE_LEVELS
                )
            } else {
                package_dirs
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(fail(format!(
                "xacro's `$(find {pkg})`: no package `{pkg}` (a package.xml with that <name>) \
                 in {searched}, nor in AMENT_PREFIX_PATH; give the folder that holds it with \
                 --package-path (or the scenario's vehicle.package_paths)"
            )));
        }
        // xacro names an argument the file uses and nobody gave: say how to give it.
        let err = String::from_utf8_lossy(&stderr);
        let hint = err
            .split("Undefined substitution argument ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .map(|a| format!("; give it with --xacro-arg {a}:=VALUE (or vehicle.xacro_args)"))
            .unwrap_or_default();
        return Err(fail(format!(
            "xacro `{}` failed ({}){}{hint}",
            program.display(),
            skidlab_core::process::describe_status(status),
            said(&stderr)
        )));
    }
    if stdout.len() as u64 > MAX_FILE_BYTES {
        return Err(fail(format!(
            "xacro's expansion is larger than {MAX_FILE_BYTES} bytes, the most of a URDF that \
             is read"
        )));
    }
    let text = String::from_utf8(stdout).map_err(|e| {
        fail(format!(
            "xacro wrote text that is not UTF-8 (byte {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    let mut said: Vec<String> = String::from_utf8_lossy(&stderr)
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .take(MAX_SAID_LINES)
        .map(str::to_owned)
        .collect();
    // xacro ignores an argument the file does not declare: a misspelt one would pass silently.
    if !args.is_empty()
        && let Ok((s, deps, _)) = run(make(Some("--deps")), &program, &label)
        && s.success()
        && let Some(declared) = declared_args(path, &String::from_utf8_lossy(&deps))
    {
        for (k, _) in args {
            if !declared.contains(k) {
                let shown: Vec<&str> = declared.iter().take(12).map(String::as_str).collect();
                let more = if declared.len() > shown.len() {
                    ", ..."
                } else {
                    ""
                };
                let list = if shown.is_empty() {
                    "none".to_owned()
                } else {
                    shown.join(", ")
                };
                said.push(format!(
                    "argument `{k}` is neither declared (<xacro:arg name=\"{k}\">) nor used \
                     (`$(arg {k})`) by {label} or the files it includes, so xacro ignores it; \
                     declared or used: {list}{more}"
                ));
            }
        }
    }
    Ok((text, said))
}

/// Runs a xacro command to its end (at most [`XACRO_TIMEOUT_S`], and not past a signal):
/// its status, standard output (at most [`MAX_FILE_BYTES`] + 1 bytes) and standard error.
fn run(
    mut cmd: Command,
    program: &Path,
    label: &str,
) -> Result<(std::process::ExitStatus, Vec<u8>, Vec<u8>), UrdfError> {
    let fail = |message: String| UrdfError::Xacro {
        path: label.to_owned(),
        message,
    };
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .map_err(|e| fail(format!("cannot run xacro `{}`: {e}", program.display())))?;
    let out = child.stdout.take().map(|s| {
        std::thread::spawn(move || {
            let mut b = Vec::new();
            let _ = s.take(MAX_FILE_BYTES + 1).read_to_end(&mut b);
            b
        })
    });
    let err = child.stderr.take().map(|s| {
        std::thread::spawn(move || {
            let mut b = Vec::new();
            let _ = s.take(64 * 1024).read_to_end(&mut b);
            b
        })
    });
    let deadline = Instant::now() + Duration::from_secs(XACRO_TIMEOUT_S);
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if skidlab_core::stop::stop_requested() => {
                stop(&mut child);
                return Err(UrdfError::Interrupted {
                    path: label.to_owned(),
                });
            }
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            Ok(None) => {
                stop(&mut child);
                return Err(fail(format!(
                    "xacro `{}` did not finish within {XACRO_TIMEOUT_S} s",
                    program.display()
                )));
            }
            Err(e) => return Err(fail(format!("cannot wait for xacro: {e}"))),
        }
    };
    // A child left in the group (a wrapper's) would keep the pipes open.
    skidlab_core::process::kill_group(child.id());
    let stdout = out.and_then(|t| t.join().ok()).unwrap_or_default();
    let stderr = err.and_then(|t| t.join().ok()).unwrap_or_default();
    Ok((status, stdout, stderr))
}

/// The argument names declared (`<xacro:arg name="...">`) or used (`$(arg NAME)`: xacro takes
/// a command-line argument there even undeclared) by the file and the files `xacro --deps`
/// listed (space-separated); `None` when a listed file cannot be read or parsed (a path with a
/// space splits): then nothing is claimed.
fn declared_args(path: &Path, deps: &str) -> Option<Vec<String>> {
    use quick_xml::events::Event;
    let mut names: Vec<String> = Vec::new();
    let files =
        std::iter::once(path.to_path_buf()).chain(deps.split_whitespace().map(PathBuf::from));
    for f in files {
        let text = std::fs::read_to_string(&f).ok()?;
        for used in text.split("$(arg ").skip(1) {
            let name: String = used
                .trim_start()
                .chars()
                .take_while(|c| *c != ')' && !c.is_whitespace())
                .collect();
            if !name.is_empty() && !names.contains(&name) {
                names.push(name);
            }
        }
        let mut reader = quick_xml::Reader::from_str(&text);
        loop {
            match reader.read_event().ok()? {
                Event::Start(e) | Event::Empty(e) if e.name().as_ref() == b"xacro:arg" => {
                    let name = e.try_get_attribute("name").ok()??.unescape_value().ok()?;
                    if !names.iter().any(|n| n == name.as_ref()) {
                        names.push(name.into_owned());
                    }
                }
                Event::Eof => break,
                _ => {}
            }
        }
    }
    Some(names)
}

/// Most lines of a successful xacro's standard error kept as warnings.
const MAX_SAID_LINES: usize = 20;

/// Kills xacro's process group and reaps xacro.
fn stop(child: &mut std::process::Child) {
    skidlab_core::process::kill_group(child.id());
    let _ = child.kill();
    let _ = child.wait();
}

/// The package that [`AMENT_SHIM`] did not find, from xacro's standard error.
fn missing_package(stderr: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(stderr);
    let at = text.find(SHIM_MISSING)? + SHIM_MISSING.len();
    let name: String = text[at..]
        .chars()
        .take_while(|c| !c.is_whitespace() && *c != '"' && *c != '\'')
        .collect();
    (!name.is_empty()).then_some(name)
}

/// The marker [`AMENT_SHIM`] puts before the name of a package it did not find.
const SHIM_MISSING: &str = "skidlab-package-not-found:";

/// xacro's standard error as the end of a message: `: ` and its text, at most
/// [`MAX_STDERR_BYTES`]; nothing if it said nothing.
fn said(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let text = text.trim();
    if text.is_empty() {
        return String::new();
    }
    let mut cut = text.len().min(MAX_STDERR_BYTES);
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    let more = if cut < text.len() { " [...]" } else { "" };
    format!(": {}{more}", &text[..cut])
}
