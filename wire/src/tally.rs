//! Counts by cause, written one way: a fixed array indexed by the cause, named by it. Every
//! "how many of each" in the project (rejected samples by why, misses by class and by kind) is
//! a [`Tally`] of its cause enum; it never allocates, totals itself, and serializes as one
//! named count per cause (`{"wrong_version": 0, "non_finite": 2, …}`).

use core::fmt;
use core::marker::PhantomData;
use core::ops::Index;
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A closed set of causes, each with a position and a name.
pub trait Cause: Copy + Eq + fmt::Debug + 'static {
    /// Every cause, in the order of their positions.
    const ALL: &'static [Self];
    /// Snake-case name used in reports.
    fn name(self) -> &'static str;
    /// Position in [`Cause::ALL`].
    fn index(self) -> usize {
        Self::ALL.iter().position(|c| *c == self).expect("every cause is in ALL")
    }
}

/// What a [`Tally`] keeps per cause: a plain count, or a count with more (the worst case).
pub trait Count: Copy + Default + fmt::Debug {
    /// How many times the cause happened.
    fn count(&self) -> u64;
    /// Adds what `other` counted.
    fn merge(&mut self, other: &Self);
}

impl Count for u64 {
    fn count(&self) -> u64 {
        *self
    }

    fn merge(&mut self, other: &u64) {
        *self = self.saturating_add(*other);
    }
}

/// What happened for each cause of `C` (`N` causes): how many times, or a richer [`Count`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tally<C: Cause, const N: usize, V: Count = u64> {
    counts: [V; N],
    cause: PhantomData<C>,
}

impl<C: Cause, const N: usize, V: Count> Default for Tally<C, N, V> {
    fn default() -> Self {
        const { assert!(N == C::ALL.len(), "a tally has one count per cause") };
        Tally { counts: [V::default(); N], cause: PhantomData }
    }
}

impl<C: Cause, const N: usize, V: Count> Tally<C, N, V> {
    /// What was counted for one cause.
    pub fn get(&self, cause: C) -> V {
        self.counts[cause.index()]
    }

    /// What is counted for one cause, to update.
    #[inline]
    pub fn get_mut(&mut self, cause: C) -> &mut V {
        &mut self.counts[cause.index()]
    }

    /// Adds everything `other` counted.
    pub fn add_all(&mut self, other: &Self) {
        for (mine, theirs) in self.counts.iter_mut().zip(other.counts.iter()) {
            mine.merge(theirs);
        }
    }

    /// What was counted per cause, in [`Cause::ALL`] order.
    pub fn counts(&self) -> [V; N] {
        self.counts
    }

    /// All counted, of every cause.
    pub fn total(&self) -> u64 {
        self.counts.iter().fold(0u64, |sum, v| sum.saturating_add(v.count()))
    }

    /// Each cause with what was counted for it, in [`Cause::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (C, V)> + '_ {
        C::ALL.iter().map(|c| (*c, self.get(*c)))
    }
}

impl<C: Cause, const N: usize> Tally<C, N> {
    /// Counts one `cause`.
    #[inline]
    pub fn record(&mut self, cause: C) {
        self.add(cause, 1);
    }

    /// Counts `n` of `cause`, saturating.
    #[inline]
    pub fn add(&mut self, cause: C, n: u64) {
        self.get_mut(cause).merge(&n);
    }
}

impl<C: Cause, const N: usize, V: Count> Index<C> for Tally<C, N, V> {
    type Output = V;

    fn index(&self, cause: C) -> &V {
        &self.counts[cause.index()]
    }
}

impl<C: Cause, const N: usize, V: Count + Serialize> Serialize for Tally<C, N, V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(N))?;
        for (cause, v) in self.iter() {
            map.serialize_entry(cause.name(), &v)?;
        }
        map.end()
    }
}

impl<'de, C: Cause, const N: usize, V: Count + Deserialize<'de>> Deserialize<'de> for Tally<C, N, V> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Counts<C: Cause, const N: usize, V>(PhantomData<(C, V)>);

        impl<'de, C: Cause, const N: usize, V: Count + Deserialize<'de>> Visitor<'de> for Counts<C, N, V> {
            type Value = Tally<C, N, V>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a count per cause name")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut tally = Tally::<C, N, V>::default();
                while let Some((name, v)) = map.next_entry::<String, V>()? {
                    let Some(cause) = C::ALL.iter().find(|c| c.name() == name) else {
                        let names: Vec<&str> = C::ALL.iter().map(|c| c.name()).collect();
                        return Err(de::Error::custom(format!("unknown cause `{name}`, expected one of {}", names.join(", "))));
                    };
                    tally.get_mut(*cause).merge(&v);
                }
                Ok(tally)
            }
        }

        deserializer.deserialize_map(Counts::<C, N, V>(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Why {
        Late,
        Lost,
    }

    impl Cause for Why {
        const ALL: &'static [Why] = &[Why::Late, Why::Lost];
        fn name(self) -> &'static str {
            match self {
                Why::Late => "late",
                Why::Lost => "lost",
            }
        }
    }

    #[test]
    fn counts_total_and_names_round_trip() {
        let mut t = Tally::<Why, 2>::default();
        t.record(Why::Lost);
        t.add(Why::Late, 3);
        t.add(Why::Lost, u64::MAX);
        assert_eq!((t[Why::Late], t.get(Why::Lost), t.total()), (3, u64::MAX, u64::MAX));
        let mut doubled = t;
        doubled.add_all(&t);
        assert_eq!(doubled.counts(), [6, u64::MAX]);
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(json, format!("{{\"late\":3,\"lost\":{}}}", u64::MAX));
        assert_eq!(serde_json::from_str::<Tally<Why, 2>>(&json).unwrap(), t);
        let err = serde_json::from_str::<Tally<Why, 2>>("{\"early\":1}").unwrap_err().to_string();
        assert!(err.contains("early") && err.contains("late"), "{err}");
    }
}
