//! `Procedural "RunProgram"` helpers (RISpec 3.2, 5.7): a program that
//! writes RIB on request.
//!
//! The renderer starts each distinct program (its command line) once per
//! frame, when a bucket first reaches the bound of a procedural that names
//! it. For every such procedural it writes one line, `detail datablock`,
//! to the program's standard input, and reads RIB from its standard
//! output up to a `\377` byte, which ends the answer. The program is kept
//! running for the procedurals after; at the end of the frame its standard
//! input is closed, and it is stopped if it has not exited a moment later.
//! Its standard error is the renderer's, so that its messages are seen.
//!
//! Requests to one program are answered one at a time, in whatever order
//! buckets reach them: a program whose answer depends only on its request
//! gives the same image whatever the number of threads.

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The byte that ends each answer of a RunProgram helper.
pub const END_OF_ANSWER: u8 = 0xFF;

/// How long a program may take to exit once its input is closed.
const EXIT_GRACE: Duration = Duration::from_secs(2);

/// How often a wait for an answer looks at the cancel flag.
const POLL: Duration = Duration::from_millis(50);

/// What the reader thread hands over: an answer, or why there is none.
type Answer = Result<Vec<u8>, String>;

/// A running helper.
struct Helper {
    child: Child,
    stdin: Option<ChildStdin>,
    answers: Receiver<Answer>,
    /// Set once the helper failed: later requests get this message.
    broken: Option<String>,
}

/// The frame's RunProgram helpers, by command line.
#[derive(Default)]
pub struct Programs {
    helpers: Mutex<HashMap<String, Arc<Mutex<Helper>>>>,
    cancel: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for Programs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.helpers.lock().map(|h| h.len()).unwrap_or(0);
        f.debug_struct("Programs").field("running", &n).finish()
    }
}

impl Programs {
    /// No helpers yet; a wait for an answer gives up once `cancel` is set.
    pub fn new(cancel: Option<Arc<AtomicBool>>) -> Self {
        Programs { helpers: Mutex::new(HashMap::new()), cancel }
    }

    /// Asks the helper of `command` (started on first use; its program is
    /// looked for in `dirs`, then on `PATH`) for the RIB of `data` at
    /// `detail`. The answer is the bytes before the `\377`.
    pub fn call(&self, command: &str, dirs: &[PathBuf], detail: f32, data: &str) -> Result<Vec<u8>, String> {
        let helper = {
            let mut map = self.helpers.lock().unwrap_or_else(|e| e.into_inner());
            match map.get(command) {
                Some(h) => h.clone(),
                None => {
                    let h = Arc::new(Mutex::new(start(command, dirs)?));
                    map.insert(command.to_string(), h.clone());
                    h
                }
            }
        };
        let mut h = helper.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(why) = &h.broken {
            return Err(why.clone());
        }
        let result = self.ask(&mut h, detail, data);
        if let Err(why) = &result {
            h.broken = Some(why.clone());
            h.stdin = None;
            let _ = h.child.kill();
        }
        result
    }

    fn ask(&self, h: &mut Helper, detail: f32, data: &str) -> Result<Vec<u8>, String> {
        let line = format!("{} {}\n", format_detail(detail), data.replace('\n', " "));
        let Some(stdin) = h.stdin.as_mut() else { return Err("the program's input is closed".to_string()) };
        if let Err(e) = stdin.write_all(line.as_bytes()).and_then(|()| stdin.flush()) {
            return Err(exited(&mut h.child, &format!("could not be written to ({e})")));
        }
        loop {
            match h.answers.recv_timeout(POLL) {
                Ok(Ok(answer)) => return Ok(answer),
                Ok(Err(why)) => return Err(exited(&mut h.child, &why)),
                Err(RecvTimeoutError::Disconnected) => return Err(exited(&mut h.child, "stopped answering")),
                Err(RecvTimeoutError::Timeout) => {
                    if self.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
                        return Err("the render was interrupted".to_string());
                    }
                }
            }
        }
    }

    /// Closes every helper's input and waits for it to exit (stopping it
    /// after a grace period). Returns a message per helper that exited
    /// with a failure status.
    pub fn finish(&self) -> Vec<String> {
        let helpers: Vec<(String, Arc<Mutex<Helper>>)> =
            std::mem::take(&mut *self.helpers.lock().unwrap_or_else(|e| e.into_inner())).into_iter().collect();
        let mut problems = Vec::new();
        for (command, h) in helpers {
            let mut h = h.lock().unwrap_or_else(|e| e.into_inner());
            h.stdin = None;
            let deadline = Instant::now() + EXIT_GRACE;
            let status = loop {
                match h.child.try_wait() {
                    Ok(Some(s)) => break Some(s),
                    Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
                    _ => {
                        let _ = h.child.kill();
                        let _ = h.child.wait();
                        break None;
                    }
                }
            };
            match status {
                Some(s) if !s.success() && h.broken.is_none() => {
                    problems.push(format!("RunProgram \"{command}\" exited with {s}"));
                }
                None if h.broken.is_none() => problems
                    .push(format!("RunProgram \"{command}\" did not exit once its input was closed and was stopped")),
                _ => {}
            }
        }
        problems
    }
}

impl Drop for Programs {
    fn drop(&mut self) {
        let helpers = self.helpers.get_mut().unwrap_or_else(|e| e.into_inner());
        for (_, h) in helpers.drain() {
            let mut h = h.lock().unwrap_or_else(|e| e.into_inner());
            h.stdin = None;
            let _ = h.child.kill();
            let _ = h.child.wait();
        }
    }
}

/// A message for a helper that failed: `why`, and its exit status if it
/// has exited.
fn exited(child: &mut Child, why: &str) -> String {
    // Give a dying program a moment to be reaped, for its status.
    let deadline = Instant::now() + Duration::from_millis(200);
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return format!("the program {why} and exited with {s}"),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            _ => return format!("the program {why}"),
        }
    }
}

/// `detail` as RISpec writes it: `%g`, with RI_INFINITY for unbounded.
fn format_detail(detail: f32) -> String {
    if detail.is_finite() {
        format!("{detail}")
    } else {
        "1e+38".to_string()
    }
}

fn start(command: &str, dirs: &[PathBuf]) -> Result<Helper, String> {
    let words = split_command(command)?;
    let Some((program, args)) = words.split_first() else {
        return Err("RunProgram needs a program to run".to_string());
    };
    let exe = find_program(program, dirs);
    let mut child = Command::new(&exe)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("cannot run \"{}\": {e}", exe.display()))?;
    let stdin = child.stdin.take();
    let Some(stdout) = child.stdout.take() else {
        let _ = child.kill();
        return Err("cannot read the program's output".to_string());
    };
    let (tx, rx) = mpsc::channel();
    // The reader thread ends at the program's end of output (or when the
    // helper, and with it the receiver, is gone).
    std::thread::Builder::new()
        .name(format!("runprogram {program}"))
        .spawn(move || {
            let mut out = BufReader::new(stdout);
            loop {
                let mut answer = Vec::new();
                match out.read_until(END_OF_ANSWER, &mut answer) {
                    Ok(0) => {
                        let _ = tx.send(Err("ended its output".to_string()));
                        return;
                    }
                    Ok(_) if answer.last() == Some(&END_OF_ANSWER) => {
                        answer.pop();
                        if tx.send(Ok(answer)).is_err() {
                            return;
                        }
                    }
                    Ok(_) => {
                        let _ = tx.send(Err("ended its output before the \\377 that ends an answer".to_string()));
                        return;
                    }
                    Err(e) => {
                        let _ = tx.send(Err(format!("could not be read from ({e})")));
                        return;
                    }
                }
            }
        })
        .map_err(|e| format!("cannot start a thread to read the program: {e}"))?;
    Ok(Helper { child, stdin, answers: rx, broken: None })
}

/// The program to run: a path is taken as given if it names a file; else
/// it is looked for in `dirs` (the procedural searchpath and the folder of
/// the RIB file), and a bare name not found there is left to `PATH`.
fn find_program(name: &str, dirs: &[PathBuf]) -> PathBuf {
    let given = PathBuf::from(name);
    if given.is_absolute() || (name.contains('/') && is_file(&given)) {
        return given;
    }
    dirs.iter().map(|d| d.join(name)).find(|p| is_file(p)).unwrap_or(given)
}

fn is_file(p: &Path) -> bool {
    p.metadata().is_ok_and(|m| m.is_file())
}

/// Splits a command line into words as a shell would, for the quoting
/// (`'...'`, `"..."`, `\`) only: nothing is expanded.
pub fn split_command(s: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        match c {
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => word.push(c),
                        None => return Err(format!("unbalanced ' in the command \"{s}\"")),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(c @ ('"' | '\\')) => word.push(c),
                            Some(c) => {
                                word.push('\\');
                                word.push(c);
                            }
                            None => return Err(format!("unbalanced \" in the command \"{s}\"")),
                        },
                        Some(c) => word.push(c),
                        None => return Err(format!("unbalanced \" in the command \"{s}\"")),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(c) = chars.next() {
                    word.push(c);
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_split_like_a_shell_without_expansion() {
        assert_eq!(split_command("  prog a  'b c' \"d \\\" e\" f\\ g $HOME").expect("balanced"), [
            "prog", "a", "b c", "d \" e", "f g", "$HOME"
        ]);
        assert_eq!(split_command("").expect("empty"), Vec::<String>::new());
        assert_eq!(split_command("''").expect("quoted"), [""]);
        assert!(split_command("prog 'open").is_err());
    }

    #[test]
    fn detail_is_written_as_a_number() {
        assert_eq!(format_detail(1234.5), "1234.5");
        assert_eq!(format_detail(f32::INFINITY), "1e+38");
    }

    #[cfg(unix)]
    #[test]
    fn a_helper_answers_each_request_and_exits_when_its_input_closes() {
        // `sh` echoes each request back as a comment, then the end byte.
        let script = r##"while read d rest; do printf "# %s %s\n\377" "$d" "$rest"; done"##;
        let p = Programs::new(None);
        let cmd = format!("sh -c '{script}'");
        let a = p.call(&cmd, &[], 12.5, "one two").expect("an answer");
        assert_eq!(a, b"# 12.5 one two\n");
        let b = p.call(&cmd, &[], 1.0, "three").expect("an answer");
        assert_eq!(b, b"# 1 three\n");
        assert!(p.finish().is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn a_helper_that_dies_gives_an_error_and_is_not_asked_again() {
        let p = Programs::new(None);
        let e = p.call("sh -c 'exit 3'", &[], 1.0, "x").expect_err("an error");
        assert!(e.contains("the program"), "{e}");
        assert_eq!(p.call("sh -c 'exit 3'", &[], 1.0, "x").expect_err("an error"), e);
        let e = p.call("no-such-program-lichtspiel", &[], 1.0, "x").expect_err("an error");
        assert!(e.contains("cannot run \"no-such-program-lichtspiel\""), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn a_wait_for_an_answer_ends_when_the_render_is_cancelled() {
        let cancel = Arc::new(AtomicBool::new(false));
        let p = Programs::new(Some(cancel.clone()));
        let c2 = cancel.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            c2.store(true, Ordering::Relaxed);
        });
        let e = p.call("sleep 30", &[], 1.0, "x").expect_err("an error");
        t.join().expect("the thread ends");
        assert!(e.contains("interrupted"), "{e}");
    }
}
