//! Outage bookkeeping of the plant: stretches of cycles without a fresh torque, detected after
//! `miss_limit` consecutive misses, with whether the controller was found dead and when it
//! answered again.

use super::report::Outage;

/// Most outages a report lists (the first ones); every outage is counted.
pub const MAX_LISTED_OUTAGES: usize = 64;

/// The plant's outages so far.
pub(super) struct Outages {
    /// The outages that ended, the first [`MAX_LISTED_OUTAGES`] of them.
    list: Vec<Outage>,
    /// The outage under way, if any.
    open: Option<Outage>,
    /// Every outage opened, listed or not.
    count: u64,
    /// Simulation and wall-clock time of the first of the silent misses in a row [s].
    first_miss: (f64, f64),
}

impl Outages {
    /// No outage yet; room for all that a report lists is reserved now.
    pub(super) fn new() -> Outages {
        Outages { list: Vec::with_capacity(MAX_LISTED_OUTAGES), open: None, count: 0, first_miss: (0.0, 0.0) }
    }

    /// Records an outage that started at `from_t` (`from_wall_s` on the wall clock, since the
    /// loop's first state) and was detected at `detected_t`, after `cycles` cycles without a
    /// fresh torque.
    pub(super) fn open(&mut self, from_t: f64, from_wall_s: f64, detected_t: f64, peer_dead: bool, cycles: u64) {
        self.close();
        self.count += 1;
        self.open = Some(Outage { from_t, detected_t, peer_dead, cycles, resumed_t: None, from_wall_s, wall_s: None });
    }

    /// Outages opened so far, listed or not.
    pub(super) fn count(&self) -> u64 {
        self.count
    }

    /// Moves the open outage to the list if there is room (its count stays).
    fn close(&mut self) {
        if let Some(outage) = self.open.take() {
            if self.list.len() < MAX_LISTED_OUTAGES {
                self.list.push(outage);
            }
        }
    }

    /// A fresh torque arrived at `t` (`wall_s` on the wall clock): an open outage ends.
    pub(super) fn fresh(&mut self, t: f64, wall_s: f64) {
        if let Some(outage) = self.open.as_mut() {
            outage.resumed_t = Some(t);
            outage.wall_s = Some((wall_s - outage.from_wall_s).max(0.0));
        }
        self.close();
    }

    /// The `consecutive`-th silent miss in a row happened at `t` (`wall_s` on the wall clock);
    /// `alive` is whether the
    /// controller was found alive, if the loop looked (it looks every `limit` silent misses,
    /// so at the outage's detection and while it lasts). A controller found dead once stays
    /// dead for the outage.
    pub(super) fn missed(&mut self, consecutive: u32, limit: u32, t: f64, wall_s: f64, alive: Option<bool>) {
        if consecutive == 1 {
            self.first_miss = (t, wall_s);
        }
        if consecutive == limit {
            let (from_t, from_wall_s) = self.first_miss;
            self.open(from_t, from_wall_s, t, alive == Some(false), u64::from(limit) - 1);
        } else if alive == Some(false) {
            if let Some(outage) = self.open.as_mut() {
                outage.peer_dead = true;
            }
        }
        if let Some(outage) = self.open.as_mut() {
            outage.cycles += 1;
        }
    }

    /// The listed outages (the first [`MAX_LISTED_OUTAGES`], the open one last), for the report.
    pub(super) fn into_list(mut self) -> Vec<Outage> {
        self.close();
        self.list
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outage_opens_at_the_limit_counts_its_cycles_and_resumes() {
        let mut outages = Outages::new();
        for (i, t) in [0.001, 0.002, 0.003, 0.004].into_iter().enumerate() {
            outages.missed(i as u32 + 1, 3, t, 10.0 * t, Some(true));
        }
        outages.fresh(0.005, 0.05);
        let list = outages.into_list();
        assert_eq!(list.len(), 1);
        let o = &list[0];
        assert_eq!((o.from_t, o.detected_t, o.peer_dead, o.cycles, o.resumed_t), (0.001, 0.003, false, 4, Some(0.005)));
        // On the wall clock it began with the first miss and lasted until the fresh torque.
        assert_eq!((o.from_wall_s, o.wall_s), (0.01, Some(0.05 - 0.01)));
    }

    #[test]
    fn a_lockstep_outage_has_no_cycles_but_its_wall_time() {
        let mut outages = Outages::new();
        // Found dead while the plant waited (simulation time stands still), answered 1.5 s later.
        outages.open(0.8, 2.0, 0.8, true, 0);
        outages.fresh(0.8, 3.5);
        let o = &outages.into_list()[0];
        assert_eq!((o.cycles, o.resumed_t, o.from_wall_s, o.wall_s), (0, Some(0.8), 2.0, Some(1.5)));
    }

    #[test]
    fn every_outage_is_counted_and_the_list_keeps_the_first_ones_intact() {
        let mut outages = Outages::new();
        let total = MAX_LISTED_OUTAGES + 36;
        for n in 0..total {
            let t0 = n as f64;
            // Outage n lasts 3 + n % 5 misses (limit 3), then resumes.
            let misses = 3 + n % 5;
            for i in 0..misses {
                outages.missed(i as u32 + 1, 3, t0 + i as f64 * 0.001, t0, Some(true));
            }
            outages.fresh(t0 + 0.5, t0 + 0.5);
        }
        // One more, still open at the end.
        for i in 0..4 {
            outages.missed(i + 1, 3, 1000.0, 1000.0, Some(false));
        }
        assert_eq!(outages.count(), total as u64 + 1);
        let list = outages.into_list();
        assert_eq!(list.len(), MAX_LISTED_OUTAGES);
        for (n, o) in list.iter().enumerate() {
            assert_eq!((o.from_t, o.cycles, o.resumed_t), (n as f64, 3 + n as u64 % 5, Some(n as f64 + 0.5)), "outage {n}");
        }
    }
}
