//! Work on a background thread whose panic becomes an error the UI shows,
//! instead of a thread that silently disappears. The volume loader, the
//! convergence sweep and the PNG export each run on one.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

/// Why a background job gave no result.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TaskError {
    #[error("could not start the {thread} thread: {reason}")]
    NotStarted { thread: &'static str, reason: String },
    /// `message` is the panic's own text (a panic's payload is a string).
    #[error("the {thread} thread panicked: {message}")]
    Panicked { thread: &'static str, message: String },
    #[error("the {thread} thread stopped without a result")]
    Vanished { thread: &'static str },
}

/// A job running on its own thread.
pub struct BackgroundTask<T> {
    name: &'static str,
    receiver: Receiver<Result<T, TaskError>>,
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
        Self::spawn_then(name, work, || {})
    }

    /// [`Self::spawn`], calling `done` on the thread once the result (or
    /// the panic) can be polled: to wake whoever polls.
    pub fn spawn_then(name: &'static str, work: impl FnOnce() -> T + Send + 'static, done: impl FnOnce() + Send + 'static) -> Self {
        let (sender, receiver) = channel();
        let spawned = std::thread::Builder::new().name(name.to_owned()).spawn(move || {
            let outcome = catch_unwind(AssertUnwindSafe(work))
                .map_err(|payload| TaskError::Panicked { thread: name, message: panic_message(payload.as_ref()) });
            let _ = sender.send(outcome);
            done();
        });
        if let Err(e) = spawned {
            // No thread: the error arrives at the first poll.
            let (sender, failed) = channel();
            let _ = sender.send(Err(TaskError::NotStarted { thread: name, reason: e.to_string() }));
            return Self { name, receiver: failed };
        }
        Self { name, receiver }
    }
}

impl<T> BackgroundTask<T> {
    /// `None` while the work runs; then its result, or why it stopped (a
    /// panic: "the loader thread panicked: <message>").
    pub fn poll(&self) -> Option<Result<T, TaskError>> {
        match self.receiver.try_recv() {
            Ok(outcome) => Some(outcome),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(TaskError::Vanished { thread: self.name })),
        }
    }

    /// Blocks until the work finishes.
    pub fn wait(self) -> Result<T, TaskError> {
        self.receiver.recv().unwrap_or(Err(TaskError::Vanished { thread: self.name }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finished<T>(task: &BackgroundTask<T>) -> Result<T, TaskError> {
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
        assert_eq!(finished(&task).unwrap_err().to_string(), "the loader thread panicked: index 9 out of range");
        let owned = BackgroundTask::spawn("export", || -> u32 { panic!("{} bytes", 12) }).wait();
        assert_eq!(owned.unwrap_err().to_string(), "the export thread panicked: 12 bytes");
    }
}
