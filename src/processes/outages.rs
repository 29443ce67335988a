//! Outage bookkeeping of the plant: stretches of cycles without a fresh torque, detected after
//! `miss_limit` consecutive misses, with whether the controller was found dead and when it
//! answered again.

use super::report::Outage;

/// Most outages a report lists; later ones are counted in the last.
const MAX_OUTAGES: usize = 64;

/// The plant's outages so far.
pub(super) struct Outages {
    list: Vec<Outage>,
    first_miss_t: f64,
}

impl Outages {
    /// No outage yet; room for all that a report lists is reserved now.
    pub(super) fn new() -> Outages {
        Outages {
            list: Vec::with_capacity(MAX_OUTAGES),
            first_miss_t: 0.0,
        }
    }

    /// Records an outage that started at `from_t` and was detected at `detected_t`.
    pub(super) fn open(&mut self, from_t: f64, detected_t: f64, peer_dead: bool) {
        if self.list.len() < MAX_OUTAGES {
            self.list.push(Outage {
                from_t,
                detected_t,
                peer_dead,
                cycles: 0,
                resumed_t: None,
            });
        }
    }

    /// Outages recorded so far.
    pub(super) fn count(&self) -> usize {
        self.list.len()
    }

    fn open_outage(&mut self) -> Option<&mut Outage> {
        self.list.last_mut().filter(|o| o.resumed_t.is_none())
    }

    /// A fresh torque arrived at `t`: an open outage ends.
    pub(super) fn fresh(&mut self, t: f64) {
        if let Some(outage) = self.open_outage() {
            outage.resumed_t = Some(t);
        }
    }

    /// The `consecutive`-th miss in a row happened at `t`; `alive` asks whether the controller
    /// is still there (only at detection, and every `limit` misses while it is silent).
    pub(super) fn missed(&mut self, consecutive: u32, limit: u32, t: f64, alive: impl FnOnce() -> bool) {
        if consecutive == 1 {
            self.first_miss_t = t;
        }
        if consecutive == limit {
            self.open(self.first_miss_t, t, !alive());
            if let Some(outage) = self.list.last_mut() {
                outage.cycles = u64::from(limit) - 1;
            }
        } else if consecutive % limit == 0 && self.open_outage().is_some_and(|o| !o.peer_dead) {
            // A silent controller may die during its silence: look again every `limit` misses.
            let dead = !alive();
            if let Some(outage) = self.open_outage() {
                outage.peer_dead = dead;
            }
        }
        if let Some(outage) = self.open_outage() {
            outage.cycles += 1;
        }
    }

    /// The outages, for the report.
    pub(super) fn into_list(self) -> Vec<Outage> {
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
            outages.missed(i as u32 + 1, 3, t, || true);
        }
        outages.fresh(0.005);
        let list = outages.into_list();
        assert_eq!(list.len(), 1);
        let o = &list[0];
        assert_eq!((o.from_t, o.detected_t, o.peer_dead, o.cycles, o.resumed_t), (0.001, 0.003, false, 4, Some(0.005)));
    }
}
