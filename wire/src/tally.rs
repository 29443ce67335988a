//! Counts by cause, written one way: a fixed array indexed by the cause, named by it. Every
//! "how many of each" in the project (rejected samples by why, misses by class) is a [`Tally`]
//! of its cause enum; it never allocates, totals itself, and serializes as one named count per
//! cause (`{"wrong_version": 0, "non_finite": 2, …}`), as the reports have always shown them.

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

/// How many times each cause of `C` happened; `N` is the number of causes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tally<C: Cause, const N: usize> {
    counts: [u64; N],
    cause: PhantomData<C>,
}

impl<C: Cause, const N: usize> Default for Tally<C, N> {
    fn default() -> Self {
        const { assert!(N == C::ALL.len(), "a tally has one count per cause") };
        Tally { counts: [0; N], cause: PhantomData }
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
        let slot = &mut self.counts[cause.index()];
        *slot = slot.saturating_add(n);
    }

    /// Adds every count of `other`.
    pub fn add_all(&mut self, other: &Self) {
        for (mine, theirs) in self.counts.iter_mut().zip(other.counts) {
            *mine = mine.saturating_add(theirs);
        }
    }

    /// The count of one cause.
    pub fn get(&self, cause: C) -> u64 {
        self.counts[cause.index()]
    }

    /// The counts in [`Cause::ALL`] order.
    pub fn counts(&self) -> [u64; N] {
        self.counts
    }

    /// All counted, of every cause.
    pub fn total(&self) -> u64 {
        self.counts.iter().fold(0u64, |sum, n| sum.saturating_add(*n))
    }

    /// Each cause with its count, in [`Cause::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (C, u64)> + '_ {
        C::ALL.iter().map(|c| (*c, self.get(*c)))
    }
}

impl<C: Cause, const N: usize> Index<C> for Tally<C, N> {
    type Output = u64;

    fn index(&self, cause: C) -> &u64 {
        &self.counts[cause.index()]
    }
}

impl<C: Cause, const N: usize> Serialize for Tally<C, N> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(N))?;
        for (cause, n) in self.iter() {
            map.serialize_entry(cause.name(), &n)?;
        }
        map.end()
    }
}

impl<'de, C: Cause, const N: usize> Deserialize<'de> for Tally<C, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Counts<C: Cause, const N: usize>(PhantomData<C>);

        impl<'de, C: Cause, const N: usize> Visitor<'de> for Counts<C, N> {
            type Value = Tally<C, N>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a count per cause name")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut tally = Tally::default();
                while let Some((name, n)) = map.next_entry::<String, u64>()? {
                    let Some(cause) = C::ALL.iter().find(|c| c.name() == name) else {
                        let names: Vec<&str> = C::ALL.iter().map(|c| c.name()).collect();
                        return Err(de::Error::custom(format!("unknown cause `{name}`, expected one of {}", names.join(", "))));
                    };
                    tally.add(*cause, n);
                }
                Ok(tally)
            }
        }

        deserializer.deserialize_map(Counts::<C, N>(PhantomData))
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
