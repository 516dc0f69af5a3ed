//! The real binary in a pseudo-terminal (issue 4): `helmsman` with no arguments, from a directory
//! without ship or script files, read through a terminal emulator (vt100). The screen is polled
//! with a generous timeout, never after a fixed sleep.

use portable_pty::{Child, CommandBuilder, MasterPty, PtySize, native_pty_system};
use std::io::{Read, Write};
use std::num::NonZeroU16;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// Long enough for a loaded CI machine; the default zig-zag takes about 3 s at 100×.
const TIMEOUT: Duration = Duration::from_secs(120);

struct Tty {
    parser: vt100::Parser,
    rx: Receiver<Vec<u8>>,
    writer: Box<dyn Write + Send>,
    master: Box<dyn MasterPty + Send>,
    child: Box<dyn Child + Send + Sync>,
    eof: bool,
    bytes: usize,
}

fn nz(n: u16) -> NonZeroU16 {
    NonZeroU16::new(n).expect("non-zero size")
}

impl Tty {
    fn spawn(args: &[&str], cwd: &Path, cols: u16, rows: u16) -> Tty {
        Self::spawn_with(args, cwd, cols, rows, &[])
    }

    fn spawn_with(args: &[&str], cwd: &Path, cols: u16, rows: u16, env: &[(&str, &str)]) -> Tty {
        let pair = native_pty_system()
            .openpty(PtySize { rows, cols, pixel_width: 0, pixel_height: 0 })
            .expect("a pseudo-terminal");
        let mut cmd = CommandBuilder::new(env!("CARGO_BIN_EXE_helmsman"));
        cmd.args(args);
        cmd.cwd(cwd);
        cmd.env("TERM", "xterm-256color");
        cmd.env_remove("NO_COLOR");
        for (k, v) in env {
            cmd.env(k, v);
        }
        let child = pair.slave.spawn_command(cmd).expect("start helmsman");
        drop(pair.slave);
        let mut reader = pair.master.try_clone_reader().expect("pty reader");
        let writer = pair.master.take_writer().expect("pty writer");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 8192];
            loop {
                match reader.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        if tx.send(buf[..n].to_vec()).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        Tty {
            parser: vt100::Parser::new(nz(rows), nz(cols), 0),
            rx,
            writer,
            master: pair.master,
            child,
            eof: false,
            bytes: 0,
        }
    }

    /// Takes in what the program wrote, waiting at most `wait` for the first bytes.
    fn pump(&mut self, wait: Duration) {
        match self.rx.recv_timeout(wait) {
            Ok(b) => {
                self.bytes += b.len();
                self.parser.process(&b);
                while let Ok(b) = self.rx.try_recv() {
                    self.bytes += b.len();
                    self.parser.process(&b);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => self.eof = true,
        }
    }

    fn screen(&self) -> String {
        self.parser.screen().contents()
    }

    /// Polls the screen until `cond` holds; panics with the screen after [`TIMEOUT`].
    fn wait_for(&mut self, what: &str, cond: impl Fn(&vt100::Screen) -> bool) {
        let start = Instant::now();
        while !cond(self.parser.screen()) {
            if start.elapsed() > TIMEOUT || self.eof {
                panic!("timed out waiting for {what} (eof: {}); the screen:\n{}", self.eof, self.screen());
            }
            self.pump(Duration::from_millis(100));
        }
    }

    fn wait_text(&mut self, text: &str) {
        let t = text.to_string();
        self.wait_for(&format!("`{text}`"), move |s| s.contents().contains(&t));
    }

    fn send(&mut self, keys: &str) {
        self.writer.write_all(keys.as_bytes()).expect("write to the pty");
        self.writer.flush().expect("flush the pty");
    }

    fn resize(&mut self, cols: u16, rows: u16) {
        self.master.resize(PtySize { rows, cols, pixel_width: 0, pixel_height: 0 }).expect("resize the pty");
        self.parser.set_size(nz(rows), nz(cols));
    }

    /// Quits with `q` and checks the exit: status 0, the alternate screen left, the cursor shown.
    fn quit_cleanly(&mut self) {
        self.send("q");
        let status = self.wait_exit();
        assert!(status.success(), "exit status {status:?}");
        assert!(!self.parser.screen().alternate_screen(), "left the alternate screen");
        assert!(!self.parser.screen().hide_cursor(), "the cursor is visible again");
    }

    /// Waits for the program to exit and for the last of its output.
    fn wait_exit(&mut self) -> portable_pty::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("child status") {
                while !self.eof && start.elapsed() < TIMEOUT {
                    self.pump(Duration::from_millis(100));
                }
                return status;
            }
            if start.elapsed() > TIMEOUT {
                let _ = self.child.kill();
                panic!("helmsman did not exit; the screen:\n{}", self.screen());
            }
            self.pump(Duration::from_millis(100));
        }
    }
}

impl Drop for Tty {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
    }
}

/// An empty directory: the workbench must run on what is compiled into it.
fn empty_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("helmsman-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The number after `label` on the screen row that has it, e.g. `8.52` from `overshoot 1  8.52°`.
fn value_after(screen: &str, label: &str) -> Option<String> {
    let row = screen.lines().find(|l| l.contains(label))?;
    let rest = &row[row.find(label)? + label.len()..];
    let v: String = rest.trim_start().chars().take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-').collect();
    (!v.is_empty()).then_some(v)
}

#[test]
fn default_zigzag_shows_helmsman_runs_first_overshoot_and_q_restores_the_terminal() {
    let dir = empty_dir("zigzag");
    let mut tty = Tty::spawn(&[], &dir, 80, 24);
    tty.wait_for("the alternate screen", |s| s.alternate_screen());
    tty.wait_text("zigzag.rhai");
    tty.wait_text("■ ended");
    tty.wait_text("overshoot 1");
    let screen = tty.screen();
    let shown = value_after(&screen, "overshoot 1").unwrap_or_else(|| panic!("no overshoot on the screen:\n{screen}"));

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--json"])
        .current_dir(&dir)
        .output()
        .expect("helmsman run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let first = json["measures"]["overshoots_deg"][0].as_f64().expect("a first overshoot");
    assert_eq!(shown, format!("{first:.2}"), "on screen vs `helmsman run --json`");
    eprintln!("{} bytes written to the terminal for the whole run", tty.bytes);

    // Resizes live, and says how big the window must be.
    tty.resize(70, 20);
    tty.wait_text("at least 80×24");
    tty.resize(80, 24);
    tty.wait_text("overshoot 1");

    tty.quit_cleanly();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `e` on a built-in script copies it into the working directory and opens it in `$EDITOR`
/// (here a `sed` that makes the zig-zag 20°/20°); the run is redone with the edited file.
#[test]
fn e_edits_a_copy_of_the_built_in_script_and_reruns_it() {
    let dir = empty_dir("edit");
    let mut tty = Tty::spawn_with(&["tui", "--factor", "max"], &dir, 100, 30, &[("EDITOR", "sed -i s/10.0/20.0/")]);
    tty.wait_text("■ ended");
    tty.wait_text("10°/10° zig-zag");
    tty.send("e");
    tty.wait_text("20°/20° zig-zag");
    let copy = std::fs::read_to_string(dir.join("zigzag.rhai")).expect("the copy");
    assert!(copy.contains("param(\"rudder\", 20.0)"), "{copy}");
    assert!(tty.screen().contains("zigzag.rhai"));
    tty.quit_cleanly();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `helmsman tui --measured FILE` in a real terminal: the MARIN 10°/10° zig-zag replayed with the
/// built-in MARIN ship, compared at the end, with the same heading RMS as `helmsman compare`.
#[test]
fn a_measured_file_is_replayed_and_compared_in_the_terminal() {
    let dir = empty_dir("replay");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kvlcc2-marin/MARIN_FREE_KVLCC2_zz_10_m.dat");
    let file = data.to_str().expect("a UTF-8 path");
    let mut tty = Tty::spawn(&["tui", "--measured", file, "--factor", "max"], &dir, 160, 48);
    tty.wait_text("replay of MARIN_FREE_KVLCC2_zz_10_m.dat");
    tty.wait_text("Disagree most");
    let screen = tty.screen();
    let shown = value_after(&screen, "heading").unwrap_or_else(|| panic!("no heading RMS:\n{screen}"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["compare", "--ship", "kvlcc2_marin.toml", "--measured", file, "--json"])
        .current_dir(&dir)
        .output()
        .expect("helmsman compare");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let rms = json["channels"][0]["rms"].as_f64().expect("the heading RMS");
    assert_eq!(json["channels"][0]["channel"], "heading");
    assert_eq!(shown, format!("{rms:.2}"), "on screen vs `helmsman compare --json`");
    tty.quit_cleanly();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kill` from outside (SIGTERM, and SIGHUP as when an SSH connection drops) quits the
/// workbench as `q` does: the alternate screen is left, the cursor shown, and the exit status
/// is the shell's 128 + the signal's number.
#[test]
fn sigterm_and_sighup_restore_the_terminal() {
    for (signal, number) in [("TERM", 15), ("HUP", 1)] {
        let dir = empty_dir(&format!("signal-{signal}"));
        let mut tty = Tty::spawn(&["tui", "--paused"], &dir, 100, 30);
        tty.wait_text("paused");
        let pid = tty.child.process_id().expect("the child's pid");
        let kill = std::process::Command::new("kill").args([format!("-{signal}"), pid.to_string()]).status();
        assert!(kill.is_ok_and(|s| s.success()), "kill -{signal} {pid}");
        let status = tty.wait_exit();
        assert_eq!(status.exit_code(), 128 + number, "SIG{signal}: {status:?}");
        assert!(!tty.parser.screen().alternate_screen(), "SIG{signal}: left the alternate screen");
        assert!(!tty.parser.screen().hide_cursor(), "SIG{signal}: the cursor is visible again");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn ctrl_c_quits_and_restores_the_terminal() {
    let dir = empty_dir("ctrlc");
    let mut tty = Tty::spawn(&["tui", "--paused", "--marker", "halfblock"], &dir, 100, 30);
    tty.wait_text("paused");
    tty.send("?");
    tty.wait_text("Manual helm");
    tty.send("\x03");
    let status = tty.wait_exit();
    assert!(status.success(), "exit status {status:?}");
    assert!(!tty.parser.screen().alternate_screen());
    assert!(!tty.parser.screen().hide_cursor());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_panic_restores_the_terminal_and_prints_the_message() {
    let dir = empty_dir("panic");
    let mut tty = Tty::spawn_with(&["tui", "--paused"], &dir, 80, 24, &[(helmsman::tui::TEST_PANIC_ENV, "1")]);
    tty.wait_text("paused");
    tty.send("!");
    let status = tty.wait_exit();
    assert!(!status.success());
    assert!(!tty.parser.screen().alternate_screen(), "left the alternate screen");
    assert!(!tty.parser.screen().hide_cursor(), "the cursor is visible again");
    assert!(tty.screen().contains("a test panic"), "the message is on the normal screen:\n{}", tty.screen());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Idle CPU use after the run has ended, measured over a few seconds from /proc (not a timed
/// test: it prints, and fails only on a busy loop). `cargo test --release --test tui_e2e -- --ignored --nocapture`
#[test]
#[ignore]
fn idle_cpu_use() {
    let dir = empty_dir("idle");
    let mut tty = Tty::spawn(&[], &dir, 160, 48);
    tty.wait_text("■ ended");
    let pid = tty.child.process_id().expect("pid");
    let ticks = || -> u64 {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc stat");
        let f: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
        f[11].parse::<u64>().unwrap_or(0) + f[12].parse::<u64>().unwrap_or(0)
    };
    let (c0, b0, t0) = (ticks(), tty.bytes, Instant::now());
    while t0.elapsed() < Duration::from_secs(5) {
        tty.pump(Duration::from_millis(200));
    }
    let (c1, b1) = (ticks(), tty.bytes);
    let secs = t0.elapsed().as_secs_f64();
    let cpu = (c1 - c0) as f64 / 100.0 / secs; // clock ticks of 10 ms
    println!("idle: {:.2} % CPU, {} bytes written in {secs:.1} s", 100.0 * cpu, b1 - b0);
    assert!(cpu < 0.05, "idle CPU {:.1} %", 100.0 * cpu);
    tty.send("q");
    tty.wait_exit();
    let _ = std::fs::remove_dir_all(&dir);
}
