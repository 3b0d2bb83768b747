// quaver.hpp: header-only C++17 wrapper over the C ABI in quaver.h.
//
// - quaver::portrait is a view of the caller's portrait bytes (nothing to free, cheap
//   to copy); quaver::player owns its aligned memory (RAII; copying a player snapshots
//   its whole state, since player memory is relocatable).
// - Every call that can fail returns quaver::status or quaver::result<T>: no
//   exceptions needed, so it works with -fno-exceptions. With exceptions enabled,
//   result<T>::value() and quaver::throw_if_error() throw quaver::error; without, they
//   abort. (No name here is one of Unreal's macros: check, verify, ensure, checkf, TEXT.)
// - Buffers are quaver::span (pointer + length), built from arrays, std::vector or any
//   contiguous container with data() and size().
#ifndef QUAVER_HPP
#define QUAVER_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <type_traits>
#include <utility>

#include "quaver.h"

#if defined(__cpp_exceptions) || defined(_CPPUNWIND)
#define QUAVER_HPP_EXCEPTIONS 1
#include <stdexcept>
#include <string>
#else
#define QUAVER_HPP_EXCEPTIONS 0
#endif

namespace quaver {

using status = qv_status;
using portrait_info = qv_portrait_info;
using player_state = qv_player_state;
using bounds = qv_bounds;
using basis_layout = qv_basis;
using basis_description = qv_basis_layout;
using transfer_layout = qv_transfer_layout;
using primitive = qv_primitive;
using attribute = qv_attribute;
using ring = qv_ring;
using hit_played = qv_hit;
using landing = qv_landing;

inline const char *describe(status s) noexcept { return qv_status_str(static_cast<qv_status_value>(s)); }

#if QUAVER_HPP_EXCEPTIONS
/// Thrown by throw_if_error() and result<T>::value() when exceptions are enabled.
class error : public std::runtime_error {
  public:
    explicit error(status s) : std::runtime_error(std::string("quaver: ") + describe(s)), status_(s) {}
    status code() const noexcept { return status_; }

  private:
    status status_;
};
#endif

/// Throws quaver::error (or aborts without exceptions) unless `s` is QV_OK.
inline void throw_if_error(status s) {
    if (s != QV_OK) {
#if QUAVER_HPP_EXCEPTIONS
        throw error(s);
#else
        std::abort();
#endif
    }
}

/// A value or the status that prevented it (an expected-style result).
template <class T> class result {
  public:
    result(T value) noexcept(std::is_nothrow_move_constructible<T>::value) : value_(std::move(value)), status_(QV_OK) {}
    result(status s) noexcept : value_(), status_(s) {}

    bool ok() const noexcept { return status_ == QV_OK; }
    explicit operator bool() const noexcept { return ok(); }
    status code() const noexcept { return status_; }

    /// The value; throws quaver::error (aborts without exceptions) on failure.
    T &value() & { throw_if_error(status_); return value_; }
    T &&value() && { throw_if_error(status_); return std::move(value_); }
    T *operator->() noexcept { return &value_; }
    T &operator*() & noexcept { return value_; }

  private:
    T value_;
    status status_;
};

/// A pointer and a length: what the C ABI takes for every buffer.
template <class T> class span {
  public:
    constexpr span() noexcept : data_(nullptr), size_(0) {}
    constexpr span(T *data, std::size_t size) noexcept : data_(data), size_(size) {}
    template <std::size_t N> constexpr span(T (&array)[N]) noexcept : data_(array), size_(N) {}
    template <class C, class = decltype(std::declval<C &>().data()), class = decltype(std::declval<C &>().size())>
    constexpr span(C &c) noexcept : data_(c.data()), size_(c.size()) {}

    constexpr T *data() const noexcept { return data_; }
    constexpr std::size_t size() const noexcept { return size_; }
    constexpr bool empty() const noexcept { return size_ == 0; }
    constexpr T &operator[](std::size_t i) const noexcept { return data_[i]; }
    constexpr T *begin() const noexcept { return data_; }
    constexpr T *end() const noexcept { return data_ + size_; }

  private:
    T *data_;
    std::size_t size_;
};

/// A validated portrait: a view of bytes the caller keeps alive and unchanged.
class portrait {
  public:
    portrait() noexcept = default;

    /// Validates `size` bytes at `data` (aligned to QV_PORTRAIT_ALIGNMENT).
    static result<portrait> open(const void *data, std::size_t size) noexcept {
        const qv_portrait *handle = nullptr;
        status s = qv_portrait_open(data, size, &handle);
        if (s != QV_OK) return s;
        portrait p;
        p.handle_ = handle;
        qv_portrait_get_info(handle, &p.info_);
        return p;
    }

    const qv_portrait *handle() const noexcept { return handle_; }
    const portrait_info &info() const noexcept { return info_; }
    std::uint32_t vertex_count() const noexcept { return info_.vertex_count; }
    std::uint32_t reduced_dim() const noexcept { return info_.reduced_dim; }
    std::uint32_t excitation_count() const noexcept { return info_.excitation_count; }

    /// Index of the excitation called `name`.
    result<std::uint32_t> find_excitation(const char *name) const noexcept {
        std::uint32_t index = 0;
        status s = qv_portrait_find_excitation(handle_, name, &index);
        if (s != QV_OK) return s;
        return index;
    }

    /// Name of excitation `index` (a view into the portrait's bytes; not NUL-terminated).
    result<span<const char>> excitation_name(std::uint32_t index) const noexcept {
        const char *name = nullptr;
        std::size_t length = 0;
        status s = qv_portrait_excitation_name(handle_, index, &name, &length);
        if (s != QV_OK) return s;
        return span<const char>(name, length);
    }

    /// The lowest and highest strength excitation `index` was baked with: what
    /// player::excite_scaled plays without clamping ({1, 1} without a strength range).
    result<std::pair<float, float>> strength_range(std::uint32_t index) const noexcept {
        float lowest = 0.0f, highest = 0.0f;
        status s = qv_portrait_strength_range(handle_, index, &lowest, &highest);
        if (s != QV_OK) return s;
        return std::pair<float, float>(lowest, highest);
    }

    /// The unit vector that is up in the portrait's frame (what the bake's gravity
    /// pulled against; +Z before format 1.9): an engine stands the body on it.
    result<std::array<float, 3>> up_axis() const noexcept {
        std::array<float, 3> up{};
        status s = qv_portrait_up_axis(handle_, up.data(), up.size());
        if (s != QV_OK) return s;
        return up;
    }

    /// The render asset's sub-meshes: 1 without one (every triangle, no material).
    std::uint32_t primitive_count() const noexcept {
        std::uint32_t n = 1;
        qv_portrait_primitive_count(handle_, &n);
        return n;
    }
    result<primitive> primitive_at(std::uint32_t index) const noexcept {
        primitive out{};
        status s = qv_portrait_primitive(handle_, index, &out);
        if (s != QV_OK) return s;
        return out;
    }
    /// Material `index`'s name, UTF-8, not NUL-terminated.
    result<span<const char>> material_name(std::uint32_t index) const noexcept {
        const char *name = nullptr;
        std::size_t length = 0;
        status s = qv_portrait_material_name(handle_, index, &name, &length);
        if (s != QV_OK) return s;
        return span<const char>(name, length);
    }
    /// A rest attribute (QV_ATTRIBUTE_NORMAL, _TANGENT, _TEXCOORD with its set, _COLOR),
    /// in place in the portrait's bytes.
    result<attribute> attribute_of(std::uint32_t kind, std::uint32_t set = 0) const noexcept {
        attribute out{};
        status s = qv_portrait_attribute(handle_, kind, set, &out);
        if (s != QV_OK) return s;
        return out;
    }
    /// Each vertex's ring, for normals and tangents on the GPU.
    result<ring> rings() const noexcept {
        ring out{};
        status s = qv_portrait_ring(handle_, &out);
        if (s != QV_OK) return s;
        return out;
    }
    /// Where excitation `index` lands (what player::hit matches against).
    result<landing> landing_of(std::uint32_t index) const noexcept {
        landing out{};
        status s = qv_portrait_landing(handle_, index, &out);
        if (s != QV_OK) return s;
        return out;
    }

    /// Where U and the rest positions lie in the portrait's bytes, for a vertex-major
    /// basis (QV_ERROR_UNSUPPORTED_LAYOUT for a blocked one: see basis_strides()).
    result<basis_layout> basis() const noexcept {
        basis_layout b{};
        status s = qv_portrait_basis(handle_, &b);
        if (s != QV_OK) return s;
        return b;
    }

    /// Where U and the rest positions lie in the portrait's bytes, in any layout, with
    /// the strides a vertex shader reads them by (bindings/shaders).
    result<basis_description> basis_strides() const noexcept {
        basis_description b{};
        status s = qv_portrait_basis_layout(handle_, &b);
        if (s != QV_OK) return s;
        return b;
    }

    /// Where the radiance transfer (AO, bent normals) lies in the portrait's bytes, for a
    /// shader that evaluates it from player::transfer_coordinates().
    result<transfer_layout> transfer() const noexcept {
        transfer_layout t{};
        status s = qv_portrait_transfer(handle_, &t);
        if (s != QV_OK) return s;
        return t;
    }

    /// The render triangles (3 × info().triangle_count indices): the index buffer.
    status triangles(span<std::uint32_t> indices) const noexcept { return qv_portrait_triangles(handle_, indices.data(), indices.size()); }

    /// The rest positions, xyz per vertex, read in place.
    span<const float> rest_positions() const noexcept {
        basis_description b{};
        if (qv_portrait_basis_layout(handle_, &b) != QV_OK) return {};
        return span<const float>(b.rest, 3 * static_cast<std::size_t>(b.vertex_count));
    }

  private:
    const qv_portrait *handle_ = nullptr;
    portrait_info info_{};
};

/// One playing instance of a portrait, in memory it owns. Not for two threads at once,
/// except positions()/normals() on disjoint ranges.
class player {
  public:
    player() noexcept = default;

    /// A player at rest under force 0.
    static result<player> create(const portrait &p) noexcept {
        player out;
        out.size_ = qv_player_memory_size(p.handle());
        if (out.size_ == 0) return QV_ERROR_NULL_POINTER;
        out.memory_ = ::operator new(out.size_, std::align_val_t{QV_PLAYER_ALIGNMENT}, std::nothrow);
        if (out.memory_ == nullptr) return QV_ERROR_BUFFER_TOO_SMALL;
        status s = qv_player_init(p.handle(), out.memory_, out.size_, &out.handle_);
        if (s != QV_OK) return s;
        out.vertices_ = p.vertex_count();
        out.reduced_dim_ = p.reduced_dim();
        return out;
    }

    player(player &&other) noexcept { swap(other); }
    player &operator=(player &&other) noexcept {
        player(std::move(other)).swap(*this);
        return *this;
    }
    /// A snapshot: the copy plays on exactly as the original would.
    player(const player &other) : size_(other.size_), vertices_(other.vertices_), reduced_dim_(other.reduced_dim_) {
        if (other.memory_ == nullptr) return;
        memory_ = ::operator new(size_, std::align_val_t{QV_PLAYER_ALIGNMENT});
        std::memcpy(memory_, other.memory_, size_);
        handle_ = static_cast<qv_player *>(memory_);
    }
    player &operator=(const player &other) {
        if (this != &other) player(other).swap(*this);
        return *this;
    }
    ~player() {
        if (memory_ != nullptr) ::operator delete(memory_, std::align_val_t{QV_PLAYER_ALIGNMENT});
    }

    qv_player *handle() const noexcept { return handle_; }
    std::uint32_t vertex_count() const noexcept { return vertices_; }

    status excite(std::uint32_t excitation) noexcept { return qv_player_excite(handle_, excitation); }
    /// `strength` times the excitation's designer impulse: plays the response (or
    /// blend of two) baked at its strengths that best matches the state after the impulse;
    /// from rest the neighbouring strengths blended; clamps outside the baked range
    /// (portrait::strength_range).
    status excite_scaled(std::uint32_t excitation, float strength) noexcept { return qv_player_excite_scaled(handle_, excitation, strength); }
    /// The impulse (1 - weight) x excitation a's + weight x excitation b's (same force): a
    /// hit between two baked directions, blending their responses; weight clamps to [0, 1].
    status excite_mix(std::uint32_t a, std::uint32_t b, float weight) noexcept { return qv_player_excite_mix(handle_, a, b, weight); }
    /// A game's contact: an impulse (N·s) at a point (m), in the portrait's frame, played
    /// as the excitation (strength, or mix) that reaches the point along that direction;
    /// QV_ERROR_NOT_FOUND, and the player unchanged, when none does.
    result<qv_hit> hit(const std::array<float, 3> &point, const std::array<float, 3> &impulse) noexcept {
        qv_hit out{};
        status s = qv_player_hit(handle_, point.data(), point.size(), impulse.data(), impulse.size(), &out);
        if (s != QV_OK) return s;
        return out;
    }
    status advance(float dt) noexcept { return qv_player_advance(handle_, dt); }
    status reset() noexcept { return qv_player_reset(handle_); }

    /// Positions of `count` vertices from `first` (all by default), xyz each.
    status positions(span<float> xyz, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) const noexcept {
        if (count == UINT32_MAX) count = first <= vertices_ ? vertices_ - first : 0;
        return qv_player_positions(handle_, first, count, xyz.data(), xyz.size());
    }

    /// Unit normals of `count` vertices from `first`; pass this frame's positions of
    /// all vertices when you have them (cheaper), or nothing to reconstruct corners.
    status normals(span<float> out, span<const float> all_positions = {}, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) const noexcept {
        if (count == UINT32_MAX) count = first <= vertices_ ? vertices_ - first : 0;
        return qv_player_normals(handle_, all_positions.data(), all_positions.size(), first, count, out.data(), out.size());
    }

    /// Radiance transfer of `count` vertices from `first`: per vertex AO in [0, 1], then
    /// the unit bent normal when the portrait stores one (portrait::transfer().channels).
    status transfer(span<float> out, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) const noexcept {
        if (count == UINT32_MAX) count = first <= vertices_ ? vertices_ - first : 0;
        return qv_player_transfer(handle_, first, count, out.data(), out.size());
    }

    /// Ambient occlusion alone, one float per vertex: about the cost of positions.
    /// Normals (3 floats a vertex) and, when `tangents` is not empty, tangents (4) that
    /// hold at any rotation, from this frame's positions of all vertices.
    status frames(span<const float> all_positions, span<float> normals, span<float> tangents = {}, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) const noexcept {
        if (count == UINT32_MAX) count = first <= vertices_ ? vertices_ - first : 0;
        return qv_player_frames(handle_, all_positions.data(), all_positions.size(), first, count, normals.data(), normals.size(), tangents.empty() ? nullptr : tangents.data(), tangents.size());
    }
    status ambient_occlusion(span<float> out, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) const noexcept {
        if (count == UINT32_MAX) count = first <= vertices_ ? vertices_ - first : 0;
        return qv_player_ambient_occlusion(handle_, first, count, out.data(), out.size());
    }

    /// The transfer coordinates c of the current state (rank floats), for a shader.
    status transfer_coordinates(span<float> out) const noexcept { return qv_player_transfer_coordinates(handle_, out.data(), out.size()); }

    /// A box containing every vertex of the current state.
    result<bounds> box() const noexcept {
        bounds b{};
        status s = qv_player_bounds(handle_, &b);
        if (s != QV_OK) return s;
        return b;
    }

    /// Positions of many players of one portrait (every pointer non-null) in one pass
    /// over the basis: player k's 3 × count floats at xyz.data() + k × stride; the same
    /// bits as positions() of each. At most QV_MAX_BATCH players a call.
    static status positions_of(span<const player *const> players, span<float> xyz, std::size_t stride, std::uint32_t first = 0, std::uint32_t count = UINT32_MAX) noexcept {
        if (players.size() > QV_MAX_BATCH) return QV_ERROR_OUT_OF_RANGE;
        const qv_player *handles[QV_MAX_BATCH];
        for (std::size_t k = 0; k < players.size(); k++) handles[k] = players[k]->handle_;
        if (count == UINT32_MAX && players.size() > 0) {
            std::uint32_t vertices = players[0]->vertices_;
            count = first <= vertices ? vertices - first : 0;
        }
        return qv_players_positions(handles, players.size(), first, count, xyz.data(), xyz.size(), stride);
    }

    /// Reduced coordinates q (reduced_dim floats), e.g. for GPU reconstruction.
    status reduced_state(span<float> q) const noexcept { return qv_player_reduced_state(handle_, q.data(), q.size()); }

    player_state state() const noexcept {
        player_state st{};
        qv_player_get_state(handle_, &st);
        return st;
    }

  private:
    void swap(player &o) noexcept {
        std::swap(memory_, o.memory_);
        std::swap(handle_, o.handle_);
        std::swap(size_, o.size_);
        std::swap(vertices_, o.vertices_);
        std::swap(reduced_dim_, o.reduced_dim_);
    }

    void *memory_ = nullptr;
    qv_player *handle_ = nullptr;
    std::size_t size_ = 0;
    std::uint32_t vertices_ = 0;
    std::uint32_t reduced_dim_ = 0;
};

} // namespace quaver

#endif // QUAVER_HPP
