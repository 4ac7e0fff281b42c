//! The look-ahead delay of 6.3 step 2.

use crate::config::LookaheadRule;

/// An item in the look-ahead ring: the item, its two decisions, and per
/// decision the length of the still run ending at it.
type Waiting<T> = (T, [bool; 2], [u64; 2]);

/// The look-ahead delay of 6.3 step 2: items wait `n` samples and leave with
/// their decisions decided over the `n` decisions after them, by the
/// [`LookaheadRule`]:
///
/// - [`LookaheadRule::Erode`] (the thesis): an item leaves marked still only
///   if it and the `n` items after it were all judged still. Whenever the
///   state changes to moving, the samples just before the change are
///   therefore already processed as moving, which removes the detector's lag.
/// - [`LookaheadRule::Open`]: an item leaves marked still only if it lies in a
///   run of at least `n + 1` consecutive still decisions (the run may begin
///   before it), so short still runs are dropped and long ones kept whole.
///
/// At the end of a stream ([`LookAhead::finish`]) the future is unknown and
/// does not veto: an item is still if the rule holds over the items that
/// remain (for `open`: or its run lasts to the end of the stream).
///
/// Up to two decisions are carried per item (the mode's detector and SillyStatus),
/// each delayed the same way. The ring is allocated once.
#[derive(Debug, Clone)]
pub struct LookAhead<T: Copy> {
    n: usize,
    rule: LookaheadRule,
    /// Item, its decisions, and per decision the number of consecutive still
    /// decisions ending at it (0 when moving).
    ring: Vec<Option<Waiting<T>>>,
    head: usize,
    len: usize,
    /// Number of items pushed so far.
    pushed: u64,
    /// Index of the last item with a moving decision, per channel.
    last_moving: [Option<u64>; 2],
    /// Consecutive still decisions up to the newest item, per channel.
    run: [u64; 2],
}

impl<T: Copy> LookAhead<T> {
    /// Delay of `n` samples with the thesis' rule ([`LookaheadRule::Erode`]).
    pub fn new(n: usize) -> Self {
        Self::with_rule(n, LookaheadRule::Erode)
    }

    /// Delay of `n` samples with the given rule.
    pub fn with_rule(n: usize, rule: LookaheadRule) -> Self {
        LookAhead {
            n,
            rule,
            ring: vec![None; n + 1],
            head: 0,
            len: 0,
            pushed: 0,
            last_moving: [None, None],
            run: [0, 0],
        }
    }

    /// The delay in samples.
    pub fn delay(&self) -> usize {
        self.n
    }

    /// The rule in use.
    pub fn rule(&self) -> LookaheadRule {
        self.rule
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Push an item with its instantaneous decisions; returns the item leaving
    /// the delay line with its delayed decisions, once `n` items wait.
    #[inline]
    pub fn push(&mut self, item: T, still: [bool; 2]) -> Option<(T, [bool; 2])> {
        let idx = self.pushed;
        for ((run, last), &s) in self.run.iter_mut().zip(&mut self.last_moving).zip(&still) {
            if s {
                *run = run.saturating_add(1);
            } else {
                *run = 0;
                *last = Some(idx);
            }
        }
        let cap = self.ring.len();
        let slot = (self.head + self.len) % cap;
        self.ring[slot] = Some((item, still, self.run));
        self.len += 1;
        self.pushed += 1;
        if self.len > self.n { self.pop() } else { None }
    }

    /// Drain one waiting item at the end of a stream: the future is unknown, so
    /// the rule is applied over the items still waiting.
    pub fn finish(&mut self) -> Option<(T, [bool; 2])> {
        if self.len == 0 { None } else { self.pop() }
    }

    fn pop(&mut self) -> Option<(T, [bool; 2])> {
        let idx = self.pushed - self.len as u64;
        let delayed = match self.rule {
            LookaheadRule::Erode => [0, 1].map(|c| self.last_moving[c].is_none_or(|m| m < idx)),
            LookaheadRule::Open => self.open_decisions()?,
        };
        let (item, _, _) = self.ring[self.head].take()?;
        self.head = (self.head + 1) % self.ring.len();
        self.len -= 1;
        Some((item, delayed))
    }

    /// The `open` rule's decisions for the oldest waiting item. Kept out of
    /// line: the thesis' `erode` rule, the default, is on every sample's path
    /// (inlined, this scan made `pipeline_step` 5 % slower).
    #[inline(never)]
    fn open_decisions(&self) -> Option<[bool; 2]> {
        let (_, still, run_back) = self.ring[self.head].as_ref()?;
        let cap = self.ring.len();
        Some([0, 1].map(|c| {
            if !still[c] {
                return false;
            }
            // consecutive still decisions from this item on, among those waiting
            let ahead = (0..self.len)
                .take_while(|&k| self.ring[(self.head + k) % cap].as_ref().is_some_and(|e| e.1[c]))
                .count() as u64;
            // the run is `run_back + ahead - 1` long; it must reach `n + 1`
            ahead == self.len as u64 || run_back[c] + ahead > self.n as u64 + 1
        }))
    }

    /// Drop everything waiting (after a reset).
    pub fn clear(&mut self) {
        for s in &mut self.ring {
            *s = None;
        }
        self.head = 0;
        self.len = 0;
    }
}
