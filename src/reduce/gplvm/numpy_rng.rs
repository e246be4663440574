//! numpy's legacy random permutation, so that the inducing inputs are the peer's.

/// numpy's legacy `RandomState(seed).permutation(n)` (MT19937, Fisher–Yates from the end with
/// masked rejection sampling), so that the inducing inputs are the peer's.
pub fn numpy_permutation(n: usize, seed: u32) -> Vec<usize> {
    let mut mt = [0u32; 624];
    mt[0] = seed;
    for i in 1..624 {
        mt[i] = 1_812_433_253u32
            .wrapping_mul(mt[i - 1] ^ (mt[i - 1] >> 30))
            .wrapping_add(i as u32);
    }
    let mut index = 624;
    let mut next = || -> u32 {
        if index >= 624 {
            for i in 0..624 {
                let y = (mt[i] & 0x8000_0000) | (mt[(i + 1) % 624] & 0x7fff_ffff);
                mt[i] = mt[(i + 397) % 624] ^ (y >> 1) ^ if y & 1 == 1 { 0x9908_b0df } else { 0 };
            }
            index = 0;
        }
        let mut y = mt[index];
        index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    };
    let mut out: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let max = i as u32;
        let mut mask = max;
        for shift in [1, 2, 4, 8, 16] {
            mask |= mask >> shift;
        }
        let j = loop {
            let v = next() & mask;
            if v <= max {
                break v as usize;
            }
        };
        out.swap(i, j);
    }
    out
}
