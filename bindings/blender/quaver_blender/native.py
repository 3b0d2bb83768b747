# The quaver player through its C ABI (include/quaver.h) with ctypes, on the shared
# library of the release archive: portraits are opened in place from 16-byte aligned
# memory, players live in aligned memory this module owns.
import ctypes
import os

u32, f32, size_t = ctypes.c_uint32, ctypes.c_float, ctypes.c_size_t


class PortraitInfo(ctypes.Structure):
    _fields_ = [(n, u32) for n in ("vertex_count", "reduced_dim", "excitation_count", "force_count", "irf_count")] + [
        (n, f32) for n in ("sample_dt", "tau_c", "lambda_")
    ] + [(n, u32) for n in ("trajectory_encoding", "has_velocities", "has_names", "has_normals", "has_bounds", "triangle_count", "has_normal_basis")]


class QuaverError(Exception):
    pass


def find_library(preferred=""):
    """The shared library: `preferred`, QUAVER_LIBRARY, or lib/ beside the quaver command."""
    names = ("libquaver.so", "libquaver.dylib", "quaver.dll")
    for path in (preferred, os.environ.get("QUAVER_LIBRARY", "")):
        if path and os.path.isfile(path):
            return path
    exe = os.environ.get("QUAVER_EXECUTABLE", "")
    for base in (os.path.dirname(exe), os.path.join(os.path.dirname(exe), "..", "lib")):
        for n in names:
            if base and os.path.isfile(os.path.join(base, n)):
                return os.path.join(base, n)
    raise QuaverError("no quaver library: set it in the add-on's preferences or QUAVER_LIBRARY (release archive: lib/libquaver.so)")


class Library:
    def __init__(self, path):
        lib = ctypes.CDLL(path)
        vp, p_vp, p_u32, p_f32 = ctypes.c_void_p, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(u32), ctypes.POINTER(f32)
        signatures = {
            "qv_status_str": ([u32], ctypes.c_char_p),
            "qv_portrait_open": ([vp, size_t, p_vp], u32),
            "qv_portrait_get_info": ([vp, ctypes.POINTER(PortraitInfo)], u32),
            "qv_portrait_excitation_name": ([vp, u32, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(size_t)], u32),
            "qv_portrait_find_excitation": ([vp, ctypes.c_char_p, p_u32], u32),
            "qv_portrait_morph_weight_scales": ([vp, p_f32, size_t], u32),
            "qv_player_memory_size": ([vp], size_t),
            "qv_player_init": ([vp, vp, size_t, p_vp], u32),
            "qv_player_reset": ([vp], u32),
            "qv_player_excite": ([vp, u32], u32),
            "qv_player_excite_scaled": ([vp, u32, f32], u32),
            "qv_player_excite_mix": ([vp, u32, u32, f32], u32),
            "qv_player_advance": ([vp, f32], u32),
            "qv_player_reduced_state": ([vp, p_f32, size_t], u32),
            "qv_player_positions": ([vp, u32, u32, p_f32, size_t], u32),
            "qv_player_ambient_occlusion": ([vp, u32, u32, p_f32, size_t], u32),
        }
        for name, (args, result) in signatures.items():
            fn = getattr(lib, name)
            fn.argtypes, fn.restype = args, result
        self.lib = lib

    def check(self, status, what):
        if status != 0:
            raise QuaverError(f"{what}: {self.lib.qv_status_str(status).decode()}")


def aligned(size):
    """A buffer of `size` bytes starting on a 16-byte boundary: (owner, address)."""
    owner = ctypes.create_string_buffer(size + 16)
    address = ctypes.addressof(owner)
    return owner, address + (-address) % 16


class Portrait:
    def __init__(self, library, data):
        self.library = library
        self.owner, self.address = aligned(len(data))
        ctypes.memmove(self.address, data, len(data))
        handle = ctypes.c_void_p()
        library.check(library.lib.qv_portrait_open(self.address, len(data), ctypes.byref(handle)), "the portrait")
        self.handle = handle
        self.info = PortraitInfo()
        library.check(library.lib.qv_portrait_get_info(handle, ctypes.byref(self.info)), "the portrait's info")

    @classmethod
    def load(cls, library, path):
        with open(path, "rb") as f:
            return cls(library, f.read())

    def names(self):
        out = []
        for e in range(self.info.excitation_count):
            name, length = ctypes.c_void_p(), size_t()
            if self.library.lib.qv_portrait_excitation_name(self.handle, e, ctypes.byref(name), ctypes.byref(length)) == 0:
                out.append(ctypes.string_at(name.value, length.value).decode())
            else:
                out.append(str(e))
        return out

    def weight_scales(self):
        r = self.info.reduced_dim
        scales = (f32 * r)()
        self.library.check(self.library.lib.qv_portrait_morph_weight_scales(self.handle, scales, r), "weight scales")
        return list(scales)


class Player:
    def __init__(self, portrait):
        self.portrait, lib = portrait, portrait.library
        size = lib.lib.qv_player_memory_size(portrait.handle)
        self.owner, address = aligned(size)
        handle = ctypes.c_void_p()
        lib.check(lib.lib.qv_player_init(portrait.handle, address, size, ctypes.byref(handle)), "the player")
        self.handle = handle
        self.lib = lib

    def reset(self):
        self.lib.check(self.lib.lib.qv_player_reset(self.handle), "reset")

    def hit(self, names, excitation, strength=None, mix_with=None, weight=0.0):
        """`excitation` by name or index; at `strength` (excite_scaled), or mixed with
        `mix_with` at `weight` (excite_mix)."""
        index = lambda e: names.index(e) if isinstance(e, str) else int(e)
        if mix_with is not None:
            status = self.lib.lib.qv_player_excite_mix(self.handle, index(excitation), index(mix_with), weight)
        elif strength is not None:
            status = self.lib.lib.qv_player_excite_scaled(self.handle, index(excitation), strength)
        else:
            status = self.lib.lib.qv_player_excite(self.handle, index(excitation))
        self.lib.check(status, f"hit {excitation}")

    def advance(self, dt):
        self.lib.check(self.lib.lib.qv_player_advance(self.handle, dt), "advance")

    def q(self):
        r = self.portrait.info.reduced_dim
        out = (f32 * r)()
        self.lib.check(self.lib.lib.qv_player_reduced_state(self.handle, out, r), "reduced state")
        return list(out)

    def positions(self):
        n = self.portrait.info.vertex_count
        out = (f32 * (3 * n))()
        self.lib.check(self.lib.lib.qv_player_positions(self.handle, 0, n, out, 3 * n), "positions")
        return out

    def ambient_occlusion(self):
        n = self.portrait.info.vertex_count
        out = (f32 * n)()
        if self.lib.lib.qv_player_ambient_occlusion(self.handle, 0, n, out, n) != 0:
            return None
        return out
