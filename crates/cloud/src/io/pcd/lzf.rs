//! LZF decompression (liblzf's format, which PCL's binary_compressed uses).
//!
//! Compression uses the `lzf-rust` crate. Decompression is written here for speed: a Kinect
//! scene is some 600,000 instructions, mostly copies shorter than 8 bytes, so what matters is the
//! cost per instruction. Copies move fixed-size blocks (8 or 32 bytes) instead of calling
//! `memmove` or looping over bytes, and short-period repeats (runs of NaN) copy by doubling. The format is small: a control byte `c < 32` is followed by `c + 1` literal
//! bytes; otherwise its top 3 bits (7 meaning "add the next byte") plus 2 give the length of a
//! copy from `((c & 31) << 8 | next byte) + 1` bytes back.

/// Decode `input` into `out`, which must be exactly as long as the decoded data.
pub fn decompress(input: &[u8], out: &mut [u8]) -> Result<(), &'static str> {
    const SHORT_INPUT: &str = "the stream ends inside an instruction";
    const LONG_OUTPUT: &str = "the stream decodes to more bytes than declared";
    let (mut ip, mut op) = (0usize, 0usize);
    while ip < input.len() {
        let ctrl = usize::from(input[ip]);
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            if ip + 32 <= input.len() && op + 32 <= out.len() {
                // Copy a fixed 32 bytes (two vector moves, no call); the bytes past `len` are
                // overwritten by what follows.
                out[op..op + 32].copy_from_slice(&input[ip..ip + 32]);
            } else {
                let src = input.get(ip..ip + len).ok_or(SHORT_INPUT)?;
                out.get_mut(op..op + len)
                    .ok_or(LONG_OUTPUT)?
                    .copy_from_slice(src);
            }
            ip += len;
            op += len;
            continue;
        }
        let mut len = ctrl >> 5;
        if len == 7 {
            len += usize::from(*input.get(ip).ok_or(SHORT_INPUT)?);
            ip += 1;
        }
        len += 2;
        let back = ((ctrl & 0x1f) << 8 | usize::from(*input.get(ip).ok_or(SHORT_INPUT)?)) + 1;
        ip += 1;
        if back > op {
            return Err("a back reference points before the start of the data");
        }
        if op + len > out.len() {
            return Err(LONG_OUTPUT);
        }
        let src = op - back;
        if back >= 8 && op + len + 8 <= out.len() {
            // Forward copy in 8-byte steps: with `back >= 8` each step reads only bytes already
            // written, so overlapping copies come out right; up to 7 bytes past `len` are
            // scratch that what follows overwrites.
            let mut k = 0;
            while k < len {
                let word: [u8; 8] = out[src + k..src + k + 8].try_into().expect("8 bytes");
                out[op + k..op + k + 8].copy_from_slice(&word);
                k += 8;
            }
        } else if back >= len {
            out.copy_within(src..src + len, op);
        } else {
            // The copy overlaps its source: the output repeats with period `back`. Copy the
            // pattern, then twice as much, and so on; each chunk only reads bytes already written.
            let mut done = 0;
            while done < len {
                let chunk = (done + back).min(len - done);
                out.copy_within(src..src + chunk, op + done);
                done += chunk;
            }
        }
        op += len;
    }
    if op != out.len() {
        return Err("the stream decodes to fewer bytes than declared");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compress(data: &[u8]) -> Vec<u8> {
        let mut out = vec![0u8; lzf_rust::max_compressed_size(data.len())];
        let n = lzf_rust::compress(data, &mut out).unwrap();
        out.truncate(n);
        out
    }

    #[test]
    fn decodes_what_lzf_rust_encodes() {
        // Runs with every short period, long runs, literals, and pseudo-random bytes.
        let mut data = Vec::new();
        for period in 1..12usize {
            for i in 0..(600 + period * 37) {
                data.push((i % period) as u8 * 17);
            }
        }
        let mut x = 0x2545_f491u32;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            data.push((x >> 24) as u8);
        }
        data.extend(std::iter::repeat_n(0x7f, 5000));
        for n in [0, 1, 2, 3, 31, 32, 33, 300, data.len()] {
            let packed = compress(&data[..n]);
            let mut out = vec![0u8; n];
            decompress(&packed, &mut out).unwrap();
            assert_eq!(out, &data[..n]);
            let mut theirs = vec![0u8; n];
            lzf_rust::decompress(&packed, &mut theirs).unwrap();
            assert_eq!(out, theirs);
        }
    }

    #[test]
    fn overlapping_copies_repeat_their_pattern() {
        // "abc" then copy 20 bytes from 3 back: abcabcabc...
        let stream = [2, b'a', b'b', b'c', 6 << 5, 2];
        let mut out = vec![0u8; 3 + 8];
        decompress(&stream, &mut out).unwrap();
        assert_eq!(&out, b"abcabcabcab");
        // One literal, then 7 + 50 + 2 = 59 copies of the byte 1 back.
        let stream = [0, b'z', 0xe0, 50, 0];
        let mut out = vec![0u8; 60];
        decompress(&stream, &mut out).unwrap();
        assert!(out.iter().all(|&b| b == b'z'));
    }

    #[test]
    fn corrupt_streams_are_errors() {
        let mut out = [0u8; 8];
        assert!(decompress(&[5, 1, 2], &mut out).is_err()); // literal past the end
        assert!(decompress(&[0, 1, 0x20, 5], &mut out).is_err()); // reference before start
        assert!(decompress(&[0xe0], &mut out).is_err()); // truncated instruction
        assert!(decompress(&[7, 1, 2, 3, 4, 5, 6, 7, 8, 0], &mut out).is_err()); // too long
        assert!(decompress(&[0, 1], &mut out).is_err()); // too short
        assert!(decompress(&[0, 1, 0xe0, 255, 0], &mut out).is_err()); // copy too long
    }
}
