//! Buffers that grow to what they hold, not to twice that.
//!
//! `Vec`'s own growth doubles a buffer's capacity; a buffer refilled every step with a few more
//! items than last time (a domain's local set, its columns, its grid's cell indices) would then
//! hold up to twice the memory it needs for the rest of the run. [`make_room`] grows to the size
//! asked and a few percent more, so a slowly growing buffer reallocates rarely and stays within
//! about 3% of its contents.

/// Makes room in `buffer` for `n` items in all (not `n` more).
pub fn make_room<T>(buffer: &mut Vec<T>, n: usize) {
    if buffer.capacity() < n {
        buffer.reserve_exact(n + n / 32 - buffer.len());
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_buffer_refilled_a_little_larger_each_time_stays_near_its_size() {
        let mut buffer: Vec<u32> = Vec::new();
        for n in (1_000_000..1_010_000).step_by(100) {
            buffer.clear();
            make_room(&mut buffer, n);
            buffer.extend(0..n as u32);
            assert!(
                buffer.capacity() <= n + n / 32,
                "{n}: {}",
                buffer.capacity()
            );
        }
        // Doubling would have left it at two million.
        assert!(buffer.capacity() < 1_050_000);
    }
}
