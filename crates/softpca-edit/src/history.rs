//! Undo/redo history: a list of snapshots with a cursor. Editing from the middle of the history
//! drops the redo branch (the usual linear model). Serde-serializable, so a session can be saved and
//! resumed with its whole history.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};

/// A linear undo/redo history of snapshots. Entry 0 is the initial state and is never removed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct History<T> {
    entries: Vec<T>,
    cursor: usize,
    /// Optional cap on the number of entries (oldest dropped first, never the initial one).
    limit: Option<usize>,
}

impl<T> History<T> {
    /// A history holding only the initial state.
    pub fn new(initial: T) -> History<T> {
        History {
            entries: vec![initial],
            cursor: 0,
            limit: None,
        }
    }

    /// The same, keeping at most `limit` entries (at least 2).
    pub fn with_limit(initial: T, limit: usize) -> History<T> {
        History {
            entries: vec![initial],
            cursor: 0,
            limit: Some(limit.max(2)),
        }
    }

    /// The current state.
    pub fn current(&self) -> &T {
        &self.entries[self.cursor]
    }

    /// The initial state.
    pub fn initial(&self) -> &T {
        &self.entries[0]
    }

    /// Position of the current state (0 = initial).
    pub fn cursor(&self) -> usize {
        self.cursor
    }

    /// All states, oldest first (including redoable ones after the cursor).
    pub fn entries(&self) -> &[T] {
        &self.entries
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Always false (the initial state is always there); for API completeness.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Record a new state after the current one, dropping anything that could be redone.
    pub fn push(&mut self, state: T) {
        self.entries.truncate(self.cursor + 1);
        self.entries.push(state);
        if let Some(limit) = self.limit
            && self.entries.len() > limit
        {
            let excess = self.entries.len() - limit;
            self.entries.drain(1..1 + excess);
        }
        self.cursor = self.entries.len() - 1;
    }

    /// Whether [`History::undo`] would move.
    pub fn can_undo(&self) -> bool {
        self.cursor > 0
    }

    /// Whether [`History::redo`] would move.
    pub fn can_redo(&self) -> bool {
        self.cursor + 1 < self.entries.len()
    }

    /// Step back; returns the new current state, or `None` at the initial state.
    pub fn undo(&mut self) -> Option<&T> {
        if self.can_undo() {
            self.cursor -= 1;
            Some(&self.entries[self.cursor])
        } else {
            None
        }
    }

    /// Step forward; returns the new current state, or `None` at the newest state.
    pub fn redo(&mut self) -> Option<&T> {
        if self.can_redo() {
            self.cursor += 1;
            Some(&self.entries[self.cursor])
        } else {
            None
        }
    }

    /// Go back to the initial state, keeping the rest redoable.
    pub fn rewind(&mut self) {
        self.cursor = 0;
    }

    /// Whether the stored cursor is consistent (checked after deserialising a saved session).
    pub fn is_consistent(&self) -> bool {
        !self.entries.is_empty() && self.cursor < self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_redo_and_branch_truncation() {
        let mut h = History::new(0);
        assert!(!h.can_undo() && !h.can_redo());
        h.push(1);
        h.push(2);
        assert_eq!(*h.current(), 2);
        assert_eq!(h.undo(), Some(&1));
        assert_eq!(h.undo(), Some(&0));
        assert_eq!(h.undo(), None);
        assert_eq!(h.redo(), Some(&1));
        // A new edit from the middle drops the redo branch (2).
        h.push(3);
        assert_eq!(h.entries(), &[0, 1, 3]);
        assert_eq!(h.redo(), None);
        h.rewind();
        assert_eq!(*h.current(), 0);
        assert_eq!(*h.initial(), 0);
        assert!(h.can_redo());
    }

    #[test]
    fn limit_keeps_the_initial_state() {
        let mut h = History::with_limit(0, 3);
        for i in 1..10 {
            h.push(i);
        }
        assert_eq!(h.entries(), &[0, 8, 9]);
        assert_eq!(*h.current(), 9);
    }

    #[test]
    fn serde_round_trip() {
        let mut h = History::new("a".to_string());
        h.push("b".into());
        h.push("c".into());
        h.undo();
        let json = serde_json::to_string(&h).unwrap();
        let back: History<String> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, h);
        assert_eq!(back.current(), "b");
        assert!(back.is_consistent());
        let broken: History<String> =
            serde_json::from_str(r#"{"entries":["a"],"cursor":4,"limit":null}"#).unwrap();
        assert!(!broken.is_consistent());
    }
}
