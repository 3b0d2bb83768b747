//! quaver for Godot 4: `QuaverBody`, a node that plays a portrait (`.qvp`) on a
//! MeshInstance3D holding its glTF export (`quaver export OUT.qvp --gltf OUT.glb`, imported
//! by Godot with its blend shapes). Each frame it advances the player and sets blend shape
//! i to q_i × `qv_portrait_morph_weight_scales`[i]; the GPU blends the shapes, so the frame
//! costs the player's microseconds and r weights. Scripts excite it by name, between two
//! excitations, or with a collision's point and impulse (`hit`).

use godot::classes::{FileAccess, INode, MeshInstance3D, Node};
use godot::prelude::*;
use quaver::{Player, PlayerState, Portrait};

struct QuaverExtension;

#[gdextension]
unsafe impl ExtensionLibrary for QuaverExtension {}

/// A portrait and its player's state, kept as bytes and state so the node owns no borrows:
/// each call reopens the portrait (a header check) and resumes the player in place.
struct Playing {
    /// The portrait, 16-byte aligned as the player reads it in place.
    words: Vec<u128>,
    len: usize,
    state: PlayerState,
    buffer: Vec<f32>,
    /// Blend shape index of each mode (−1: the mesh has no such shape).
    shapes: Vec<i32>,
    scales: Vec<f32>,
    /// This frame's q.
    q: Vec<f32>,
}

impl Playing {
    fn open(bytes: &[u8]) -> Result<Self, String> {
        let mut words = vec![0u128; bytes.len().div_ceil(16).max(1)];
        // SAFETY: u128 words own at least bytes.len() bytes; u8 has no alignment needs.
        unsafe { std::slice::from_raw_parts_mut(words.as_mut_ptr().cast::<u8>(), bytes.len()) }.copy_from_slice(bytes);
        // SAFETY: the words own bytes.len() initialised bytes.
        let view = unsafe { std::slice::from_raw_parts(words.as_ptr().cast::<u8>(), bytes.len()) };
        let portrait = Portrait::open(view).map_err(|s| s.to_string())?;
        let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
        let state = Player::new(portrait, &mut buffer).map_err(|s| s.to_string())?.state();
        let r = portrait.reduced_dim();
        let mut scales = vec![1.0f32; r];
        quaver::morph::weight_scales(&portrait, &mut scales).map_err(|s| s.to_string())?;
        Ok(Playing { words, len: bytes.len(), state, buffer, shapes: vec![-1; r], scales, q: vec![0.0; r] })
    }

    fn bytes(&self) -> &[u8] {
        // SAFETY: the words own `len` initialised bytes.
        unsafe { std::slice::from_raw_parts(self.words.as_ptr().cast::<u8>(), self.len) }
    }

    /// Runs `f` on the resumed player and keeps its new state when it succeeds.
    fn with<T>(&mut self, f: impl FnOnce(&mut Player<'_, '_>) -> quaver::QvResult<T>) -> quaver::QvResult<T> {
        // SAFETY: as `bytes`, borrowed apart from the buffer and state below.
        let bytes = unsafe { std::slice::from_raw_parts(self.words.as_ptr().cast::<u8>(), self.len) };
        let portrait = Portrait::reopen(bytes)?;
        let mut player = Player::resume(portrait, self.state, &mut self.buffer)?;
        let out = f(&mut player)?;
        self.state = player.state();
        Ok(out)
    }
}

/// Plays a portrait on the blend shapes of a MeshInstance3D.
#[derive(GodotClass)]
#[class(base = Node)]
pub struct QuaverBody {
    /// The portrait file (`res://` works in exported games: add `*.qvp` to the export's
    /// non-resource filters).
    #[export]
    portrait_path: GString,
    /// The MeshInstance3D of the portrait's glTF export.
    #[export]
    mesh: NodePath,
    /// Seconds of simulated time per second of game time.
    #[export]
    time_scale: f32,
    playing: Option<Playing>,
    base: Base<Node>,
}

#[godot_api]
impl INode for QuaverBody {
    fn init(base: Base<Node>) -> Self {
        Self { portrait_path: GString::new(), mesh: NodePath::default(), time_scale: 1.0, playing: None, base }
    }

    fn ready(&mut self) {
        let bytes = FileAccess::get_file_as_bytes(&self.portrait_path);
        match Playing::open(bytes.as_slice()) {
            Ok(mut playing) => {
                if let Some(mut target) = self.target() {
                    playing.shapes = (0..playing.scales.len()).map(|i| target.find_blend_shape_by_name(&StringName::from(&format!("q{i}")))).collect();
                }
                self.playing = Some(playing);
                self.apply();
            }
            Err(e) => godot_error!("quaver: {}: {e}", self.portrait_path),
        }
    }

    fn process(&mut self, delta: f64) {
        let dt = delta as f32 * self.time_scale;
        if let Some(playing) = &mut self.playing {
            if playing.with(|p| p.advance(dt)).is_ok() {
                self.apply();
            }
        }
    }
}

#[godot_api]
impl QuaverBody {
    /// Plays the excitation called `name` at `strength` times its designed impulse;
    /// false if there is none.
    #[func]
    fn excite(&mut self, name: GString, strength: f32) -> bool {
        let name = name.to_string();
        self.playing.as_mut().is_some_and(|p| p.with(|pl| pl.portrait().find_excitation(name.as_bytes()).and_then(|e| pl.excite_scaled(e, strength))).is_ok())
    }

    /// A hit between excitations `a` and `b` (same force) at `weight` of b's impulse.
    #[func]
    fn excite_between(&mut self, a: GString, b: GString, weight: f32) -> bool {
        let (a, b) = (a.to_string(), b.to_string());
        self.playing.as_mut().is_some_and(|p| {
            p.with(|pl| {
                let (ia, ib) = (pl.portrait().find_excitation(a.as_bytes())?, pl.portrait().find_excitation(b.as_bytes())?);
                pl.excite_mix(ia, ib, weight)
            })
            .is_ok()
        })
    }

    /// A contact from the game's physics, world space (a collision's point and impulse,
    /// N·s): plays the excitation that lands there along that direction; false, and
    /// nothing changes, when none does.
    #[func]
    fn hit(&mut self, point: Vector3, impulse: Vector3) -> bool {
        // The export's node carries the portrait's frame: its inverse takes world to it.
        let Some(target) = self.target() else { return false };
        let to_local = target.get_global_transform().affine_inverse();
        let (p, j) = (to_local * point, to_local.basis * impulse);
        self.playing.as_mut().is_some_and(|pl| pl.with(|player| player.hit([p.x, p.y, p.z], [j.x, j.y, j.z])).is_ok())
    }

    /// Back to rest.
    #[func]
    fn reset(&mut self) {
        if let Some(p) = &mut self.playing {
            let _ = p.with(|pl| pl.reset());
        }
        self.apply();
    }

    /// The excitation names, in palette order.
    #[func]
    fn palette(&self) -> PackedStringArray {
        let Some(p) = &self.playing else { return PackedStringArray::new() };
        let Ok(portrait) = Portrait::reopen(p.bytes()) else { return PackedStringArray::new() };
        (0..portrait.meta().excitation_count).map(|e| GString::from(portrait.name(e).unwrap_or(""))).collect()
    }
}

impl QuaverBody {
    fn target(&self) -> Option<Gd<MeshInstance3D>> {
        self.base().try_get_node_as::<MeshInstance3D>(&self.mesh)
    }

    /// The player's q, scaled, into the blend shapes.
    fn apply(&mut self) {
        let Some(mut target) = self.target() else { return };
        let Some(p) = &mut self.playing else { return };
        let mut q = std::mem::take(&mut p.q);
        let read = p.with(|pl| {
            q.copy_from_slice(pl.reduced_state());
            Ok(())
        });
        if read.is_ok() {
            for ((&shape, &scale), &x) in p.shapes.iter().zip(&p.scales).zip(&q) {
                if shape >= 0 {
                    target.set_blend_shape_value(shape, x * scale);
                }
            }
        }
        p.q = q;
    }
}
