//! Fixed-length arrays read from TOML: exactly their length, so that `[0.0, 0.6, 9.0]` for a
//! pair is an error rather than a silently dropped third number (serde's own arrays read the
//! first elements and ignore the rest).

use std::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, Error, IgnoredAny, SeqAccess, Visitor};

/// Deserializes an array of exactly `N` elements (use with `#[serde(deserialize_with =
/// "exact")]`); another length is an error that says how many were given.
pub fn exact<'de, D, T, const N: usize>(deserializer: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    /// Visits a sequence of `N` `T`s.
    struct Exact<T, const N: usize>(PhantomData<T>);

    impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for Exact<T, N> {
        type Value = [T; N];

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "an array of exactly {N} values")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
            let mut items = Vec::with_capacity(N);
            while let Some(item) = seq.next_element()? {
                if items.len() == N {
                    let mut given = N + 1;
                    while seq.next_element::<IgnoredAny>()?.is_some() {
                        given += 1;
                    }
                    return Err(A::Error::invalid_length(given, &self));
                }
                items.push(item);
            }
            let given = items.len();
            items
                .try_into()
                .map_err(|_| A::Error::invalid_length(given, &self))
        }
    }

    deserializer.deserialize_seq(Exact::<T, N>(PhantomData))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct Pair {
        #[serde(deserialize_with = "exact")]
        range: [f32; 2],
    }

    #[test]
    fn only_the_stated_length_is_read() {
        let pair: Pair = toml::from_str("range = [1.0, 2.0]").unwrap();
        assert_eq!(pair.range, [1.0, 2.0]);
        for (text, given) in [
            ("range = [1.0]", "1"),
            ("range = [1.0, 2.0, 9.0]", "3"),
            ("range = []", "0"),
        ] {
            let err = toml::from_str::<Pair>(text).unwrap_err().to_string();
            assert!(
                err.contains(&format!("invalid length {given}")) && err.contains("exactly 2"),
                "{err}"
            );
        }
    }
}
