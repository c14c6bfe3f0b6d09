//! The one timing statistic of the workspace: the median of repeated durations. Every command
//! and bench that times repeats (`gpgpu edt --repeat`, `gpgpu distmap bake --repeat`, the
//! renderer's frame time, `gpgpu bench`, the cloth sweep) reports it, so their figures compare.

use std::time::Duration;

/// The median of `samples`, in any order: the middle one of the sorted samples, and for an even
/// count the mean of the two middle ones (rounded down to the nanosecond). Zero when there are
/// none.
pub fn median(samples: &[Duration]) -> Duration {
    let mut s = samples.to_vec();
    s.sort_unstable();
    let n = s.len();
    match n {
        0 => Duration::ZERO,
        _ if n % 2 == 1 => s[n / 2],
        _ => {
            let (a, b) = (s[n / 2 - 1], s[n / 2]);
            // a + (b - a) / 2 cannot overflow where a + b could.
            a + (b - a) / 2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_counts_take_the_middle_and_even_counts_the_mean_of_the_two_middle() {
        let ms = Duration::from_millis;
        assert_eq!(median(&[ms(5), ms(1), ms(3)]), ms(3));
        assert_eq!(median(&[ms(1), ms(100), ms(4), ms(2)]), ms(3));
        assert_eq!(median(&[ms(7)]), ms(7));
        assert_eq!(median(&[]), Duration::ZERO);
        assert_eq!(
            median(&[Duration::from_nanos(1), Duration::from_nanos(2)]),
            Duration::from_nanos(1)
        );
        assert_eq!(median(&[Duration::MAX, Duration::MAX]), Duration::MAX);
    }
}
