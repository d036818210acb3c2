//! Work on a background thread whose panic becomes an error the UI shows,
//! instead of a thread that silently disappears. The volume loader, the
//! convergence sweep and the PNG export each run on one.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

/// A job running on its own thread.
pub struct BackgroundTask<T> {
    name: &'static str,
    receiver: Receiver<Result<T, String>>,
}

/// The text of a panic's payload (`panic!` gives a `&str` or a `String`).
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

impl<T: Send + 'static> BackgroundTask<T> {
    /// Starts `work` on a thread called `name` (shown in the error of a panic).
    pub fn spawn(name: &'static str, work: impl FnOnce() -> T + Send + 'static) -> Self {
        let (sender, receiver) = channel();
        let spawned = std::thread::Builder::new().name(name.to_owned()).spawn(move || {
            let outcome = catch_unwind(AssertUnwindSafe(work)).map_err(|payload| panic_message(payload.as_ref()));
            let _ = sender.send(outcome);
        });
        if let Err(e) = spawned {
            // No thread: the error arrives at the first poll.
            let (sender, failed) = channel();
            let _ = sender.send(Err(format!("could not start the {name} thread: {e}")));
            return Self { name, receiver: failed };
        }
        Self { name, receiver }
    }
}

impl<T> BackgroundTask<T> {
    /// `None` while the work runs; then its result, or why it stopped (a
    /// panic: "the loader thread panicked: <message>").
    pub fn poll(&self) -> Option<Result<T, String>> {
        match self.receiver.try_recv() {
            Ok(outcome) => Some(outcome.map_err(|m| self.panicked(&m))),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(format!("the {} thread stopped without a result", self.name))),
        }
    }

    /// Blocks until the work finishes.
    pub fn wait(self) -> Result<T, String> {
        match self.receiver.recv() {
            Ok(outcome) => outcome.map_err(|m| self.panicked(&m)),
            Err(_) => Err(format!("the {} thread stopped without a result", self.name)),
        }
    }

    fn panicked(&self, message: &str) -> String {
        if message.starts_with("could not start") {
            return message.to_owned();
        }
        format!("the {} thread panicked: {message}", self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finished<T>(task: &BackgroundTask<T>) -> Result<T, String> {
        loop {
            if let Some(r) = task.poll() {
                return r;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }

    #[test]
    fn a_result_arrives_once_the_work_is_done() {
        let task = BackgroundTask::spawn("adder", || 2 + 2);
        assert_eq!(finished(&task), Ok(4));
        assert_eq!(BackgroundTask::spawn("adder", || 3).wait(), Ok(3));
    }

    #[test]
    fn a_panic_becomes_an_error_naming_the_thread_and_the_message() {
        let task = BackgroundTask::spawn("loader", || -> u32 { panic!("index 9 out of range") });
        assert_eq!(finished(&task), Err("the loader thread panicked: index 9 out of range".to_owned()));
        let owned = BackgroundTask::spawn("export", || -> u32 { panic!("{} bytes", 12) }).wait();
        assert_eq!(owned, Err("the export thread panicked: 12 bytes".to_owned()));
    }
}
