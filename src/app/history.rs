//! Undo/redo of parameter changes. The app shows the history the state it
//! ended each frame with ([`History::observe`]); a run of changes without a
//! settled frame in between (a slider drag, a held key, the animated light) is
//! one undo step. A step ends once the state was unchanged for a frame while
//! nothing was held (no pointer button, no key). What the workbench's undo
//! covers is [`UndoState`]; the app's undo and redo restore it.

use crate::app::compare;
use crate::params::RenderParams;

/// Undo steps kept; the oldest go first.
pub const MAX_UNDO: usize = 200;

pub struct History<T> {
    undo: Vec<T>,
    redo: Vec<T>,
    /// The state at the end of the last observed frame.
    last: T,
    /// A change is in progress: further changes join its undo step.
    open: bool,
}

impl<T: Clone + PartialEq> History<T> {
    pub fn new(initial: T) -> Self {
        Self { undo: Vec::new(), redo: Vec::new(), last: initial, open: false }
    }

    /// Records the state at the end of a frame. `interacting`: a pointer
    /// button or key is held, so an unchanged frame does not end the step.
    pub fn observe(&mut self, current: &T, interacting: bool) {
        if *current != self.last {
            if !self.open {
                self.undo.push(self.last.clone());
                if self.undo.len() > MAX_UNDO {
                    self.undo.remove(0);
                }
                self.redo.clear();
                self.open = true;
            }
            self.last = current.clone();
        } else if !interacting {
            self.open = false;
        }
    }

    /// The state before the last step, if any; `current` becomes redoable.
    pub fn undo(&mut self, current: &T) -> Option<T> {
        let previous = self.undo.pop()?;
        self.redo.push(current.clone());
        self.restore(previous)
    }

    /// The state the last undo left, if any.
    pub fn redo(&mut self, current: &T) -> Option<T> {
        let next = self.redo.pop()?;
        self.undo.push(current.clone());
        self.restore(next)
    }

    fn restore(&mut self, state: T) -> Option<T> {
        self.last = state.clone();
        self.open = false;
        Some(state)
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }
}

/// What undo restores: the shared parameters and the compare views' settings.
#[derive(Clone, Debug, PartialEq)]
pub struct UndoState {
    pub params: RenderParams,
    pub compare: compare::CompareSettings,
}

impl crate::app::WorkbenchApp {
    /// The state undo covers.
    pub fn undo_state(&self) -> UndoState {
        UndoState { params: self.params.clone(), compare: self.compare.settings.clone() }
    }

    fn restore(&mut self, state: UndoState) {
        self.params = state.params;
        self.compare.settings = state.compare;
        self.viewport.light_animation = None;
        // It spoke of a value typed before; the restored one is in range.
        self.clamp_notice = None;
    }

    /// Whether the drag in progress has changed the parameters.
    pub(in crate::app) fn drag_changed_something(&self) -> bool {
        self.viewport.drag_start.as_ref().is_some_and(|start| start.params != self.params || start.compare != self.compare.settings)
    }

    /// Ctrl+Z: back to before the last parameter change.
    pub fn undo(&mut self) {
        let current = self.undo_state();
        if let Some(state) = self.history.undo(&current) {
            self.restore(state);
        }
    }

    /// Ctrl+Shift+Z: the change the last undo took back.
    pub fn redo(&mut self) {
        let current = self.undo_state();
        if let Some(state) = self.history.redo(&current) {
            self.restore(state);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drag_is_one_step_and_redo_follows_undo() {
        let mut h = History::new(0);
        // A drag: 1, 2, 2 (pointer still down), 3, then released.
        h.observe(&1, true);
        h.observe(&2, true);
        h.observe(&2, true);
        h.observe(&3, true);
        h.observe(&3, false);
        // A click: one change, then a settled frame.
        h.observe(&10, false);
        h.observe(&10, false);
        assert_eq!(h.undo_len(), 2);
        assert_eq!(h.undo(&10), Some(3));
        assert_eq!(h.undo(&3), Some(0));
        assert_eq!(h.undo(&0), None);
        assert_eq!(h.redo(&0), Some(3));
        // Restoring does not record a step by itself.
        h.observe(&3, false);
        assert_eq!(h.undo_len(), 1);
        assert!(h.can_redo());
        // A new change drops the redo branch.
        h.observe(&4, false);
        assert!(!h.can_redo());
        assert_eq!(h.undo(&4), Some(3));
    }

    #[test]
    fn history_is_bounded() {
        let mut h = History::new(0usize);
        for i in 1..=MAX_UNDO + 50 {
            h.observe(&i, false);
            h.observe(&i, false);
        }
        assert_eq!(h.undo_len(), MAX_UNDO);
    }
}
