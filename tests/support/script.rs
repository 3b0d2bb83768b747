//! One playback script and the Rust player's output for it, in the text format the C,
//! C# and other binding tests print: one line of f32 bit patterns per output token.

use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;

macro_rules! v0_1_calls {
    () => {
        "p b e0 a0.016666668 p n b a0.016666668 p a0.05 p e1 a0.001 p n a0.3 p b e2 e2 a0 p a0.1 p n b a1.5 p e0 a0.0123 p a100 p n b"
    };
}

/// e: excite, a: advance, p: positions, n: normals (corners reconstructed), b: bounds:
/// the calls a program built against the frozen v0.1 header has.
#[allow(dead_code)] // played by tests/c_abi.rs only; tests/embedding.rs includes this file too
pub const SCRIPT_V0_1: &str = v0_1_calls!();

/// `SCRIPT_V0_1`, then sEXS: excite E at strength S (`excite_scaled`; the portraits the
/// tests play have at least 5 excitations), and mA/BxW: the mix of A and B with weight
/// W (`excite_mix`; excitations 0, 2, 3 and 4 share a force, 3 and 4 being strength
/// levels of 0; where the portrait has a `MIXW` level of 0 and 2 at 0.5, m2/0x0.3 blends
/// 2 with it).
pub const SCRIPT: &str = concat!(
    v0_1_calls!(),
    " s0x1.5 a0.02 p b s4x0.7 a0.03 p n s0x9 a0.5 p m0/3x0.3 a0.02 p m4/0x0.8 a0.1 p n m3/4x2 a0.05 p m2/0x0.3 a0.04 p b m0/2x0.5 a0.02 p"
);

/// Lines of output `SCRIPT` produces.
pub fn output_lines() -> usize {
    SCRIPT.split_whitespace().filter(|t| matches!(*t, "p" | "n" | "b")).count()
}

/// `SCRIPT` through the Rust player on `portrait_bytes`.
pub fn rust_script_output(portrait_bytes: &[u8]) -> String {
    rust_output(portrait_bytes, SCRIPT)
}

/// `script` through the Rust player on `portrait_bytes`.
pub fn rust_output(portrait_bytes: &[u8], script: &str) -> String {
    let bytes = AlignedBytes::new(portrait_bytes);
    let portrait = Portrait::open(&bytes).unwrap();
    let vertices = portrait.meta().vertex_count;
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    let mut xyz = vec![0.0f32; 3 * vertices as usize];
    let mut out = String::new();
    let mut line = |values: &[f32]| {
        out.extend(values.iter().map(|x| format!("{:08x}", x.to_bits())));
        out.push('\n');
    };
    for token in script.split_whitespace() {
        let (op, arg) = token.split_at(1);
        match op {
            "e" => player.excite(arg.parse().unwrap()).unwrap(),
            "s" => {
                let (e, strength) = arg.split_once('x').unwrap();
                player.excite_scaled(e.parse().unwrap(), strength.parse().unwrap()).unwrap()
            }
            "m" => {
                let (pair, weight) = arg.split_once('x').unwrap();
                let (a, b) = pair.split_once('/').unwrap();
                player.excite_mix(a.parse().unwrap(), b.parse().unwrap(), weight.parse().unwrap()).unwrap()
            }
            "a" => player.advance(arg.parse().unwrap()).unwrap(),
            "p" => {
                player.positions(0, vertices, &mut xyz).unwrap();
                line(&xyz);
            }
            "n" => {
                player.normals(None, 0, vertices, &mut xyz).unwrap();
                line(&xyz);
            }
            _ => line(&player.bounds().unwrap()),
        }
    }
    out
}
