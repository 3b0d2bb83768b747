// The C++ wrapper against the C ABI it wraps, on one portrait: the same bits, RAII that
// snapshots and moves, statuses as results, exceptions only where enabled.
// Usage: wrapper_test PORTRAIT.qvp
#include "quaver.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>

#define CHECK(cond)                                                            \
    do {                                                                       \
        if (!(cond)) {                                                         \
            std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
            std::exit(1);                                                      \
        }                                                                      \
    } while (0)

struct alignas(QV_PORTRAIT_ALIGNMENT) block {
    unsigned char bytes[QV_PORTRAIT_ALIGNMENT];
};

int main(int argc, char **argv) {
    CHECK(argc == 2);
    std::ifstream file(argv[1], std::ios::binary);
    std::vector<char> raw((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    CHECK(!raw.empty());
    std::vector<block> storage((raw.size() + sizeof(block) - 1) / sizeof(block));
    std::memcpy(storage.data(), raw.data(), raw.size());

    // Failures come back as results carrying the status.
    auto bad = quaver::portrait::open(storage.data(), raw.size() - 1);
    CHECK(!bad && bad.code() == QV_ERROR_TRUNCATED);
    auto opened = quaver::portrait::open(storage.data(), raw.size());
    CHECK(opened.ok());
    quaver::portrait portrait = opened.value();
    CHECK(portrait.vertex_count() > 0 && portrait.info().has_normals == 1);
    CHECK(portrait.find_excitation("no such thing").code() == QV_ERROR_NOT_FOUND);
    std::uint32_t push = portrait.find_excitation("push0").value();
    auto name = portrait.excitation_name(push).value();
    CHECK(name.size() == 5 && std::memcmp(name.data(), "push0", 5) == 0);
    CHECK(portrait.excitation_name(portrait.excitation_count()).code() == QV_ERROR_OUT_OF_RANGE);
    CHECK(portrait.rest_positions().size() == 3 * std::size_t(portrait.vertex_count()));
    std::vector<std::uint32_t> indices(3 * std::size_t(portrait.info().triangle_count));
    CHECK(!indices.empty() && portrait.triangles(indices) == QV_OK);
    for (std::uint32_t i : indices) CHECK(i < portrait.vertex_count());

    auto created = quaver::player::create(portrait);
    CHECK(created.ok());
    quaver::player a = std::move(created.value());
    const std::size_t n = 3 * std::size_t(portrait.vertex_count());
    std::vector<float> wrapped(n), direct(n), normals(n), own(n);

    // Same calls through the wrapper and the C ABI give the same bits.
    const qv_portrait *handle = portrait.handle();
    std::vector<block> memory((qv_player_memory_size(handle) + sizeof(block) - 1) / sizeof(block));
    qv_player *c_player = nullptr;
    CHECK(qv_player_init(handle, memory.data(), memory.size() * sizeof(block), &c_player) == QV_OK);
    for (int frame = 0; frame < 120; frame++) {
        if (frame % 30 == 0) {
            CHECK(a.excite(push) == QV_OK);
            CHECK(qv_player_excite(c_player, push) == QV_OK);
        }
        if (frame % 30 == 15) {
            CHECK(a.excite_scaled(0, 0.8f) == QV_OK);
            CHECK(qv_player_excite_scaled(c_player, 0, 0.8f) == QV_OK);
        }
        CHECK(a.advance(1.0f / 60.0f) == QV_OK);
        CHECK(qv_player_advance(c_player, 1.0f / 60.0f) == QV_OK);
        CHECK(a.positions(wrapped) == QV_OK);
        CHECK(qv_player_positions(c_player, 0, portrait.vertex_count(), direct.data(), n) == QV_OK);
        CHECK(std::memcmp(wrapped.data(), direct.data(), n * sizeof(float)) == 0);
        auto box = a.box();
        CHECK(box.ok());
        for (std::size_t i = 0; i < n; i += 3)
            for (int k = 0; k < 3; k++) CHECK(box->min[k] <= wrapped[i + k] && wrapped[i + k] <= box->max[k]);
    }
    CHECK(a.normals(normals, wrapped) == QV_OK);
    CHECK(a.normals(own) == QV_OK);
    for (std::size_t i = 0; i < n; i++) CHECK(std::fabs(normals[i] - own[i]) < 1e-5f);
    // Radiance transfer: AO alone is the AO channel, both in [0, 1].
    auto transfer = portrait.transfer();
    CHECK(transfer.ok() && transfer->channels == 4 && transfer->vertex_count == portrait.vertex_count());
    std::vector<float> shade(4 * std::size_t(portrait.vertex_count())), ao(portrait.vertex_count()), coords(transfer->rank);
    CHECK(a.transfer(shade) == QV_OK && a.ambient_occlusion(ao) == QV_OK && a.transfer_coordinates(coords) == QV_OK);
    for (std::size_t v = 0; v < ao.size(); v++) CHECK(ao[v] == shade[4 * v] && ao[v] >= 0.0f && ao[v] <= 1.0f);
    CHECK(a.ambient_occlusion(quaver::span<float>(ao.data(), ao.size() - 1)) == QV_ERROR_BUFFER_TOO_SMALL);
    // A range, and errors that leave the buffer alone.
    float three[3] = {-7.0f, -7.0f, -7.0f};
    CHECK(a.positions(three, 1, 1) == QV_OK && three[0] == wrapped[3]);
    three[0] = -7.0f;
    CHECK(a.positions(three, 0, 2) == QV_ERROR_BUFFER_TOO_SMALL && three[0] == -7.0f);
    CHECK(a.advance(-1.0f) == QV_ERROR_OUT_OF_RANGE);
    CHECK(a.excite(portrait.excitation_count()) == QV_ERROR_OUT_OF_RANGE);
    CHECK(a.excite_scaled(push, -1.0f) == QV_ERROR_OUT_OF_RANGE);
    CHECK(portrait.strength_range(portrait.excitation_count()).code() == QV_ERROR_OUT_OF_RANGE);
    auto range = portrait.strength_range(push);
    CHECK(range.ok() && range->first <= 1.0f && range->second >= 1.0f);

    // Copy = snapshot: both play on identically; the moved-from player is empty.
    quaver::player b = a;
    CHECK(a.advance(0.25f) == QV_OK && b.advance(0.25f) == QV_OK);
    CHECK(a.positions(wrapped) == QV_OK && b.positions(direct) == QV_OK);
    CHECK(std::memcmp(wrapped.data(), direct.data(), n * sizeof(float)) == 0);
    quaver::player c = std::move(b);
    CHECK(b.handle() == nullptr && c.handle() != nullptr);
    CHECK(b.advance(0.1f) == QV_ERROR_NULL_POINTER);
    CHECK(c.state().at_rest == a.state().at_rest);

    // Reduced state and the basis: p = p_rest + U q by strides gives the positions.
    std::vector<float> q(portrait.reduced_dim());
    CHECK(a.reduced_state(q) == QV_OK);
    auto basis = portrait.basis().value();
    CHECK(portrait.info().has_normal_basis == 1 && basis.normal_rest != nullptr && basis.normal_basis != nullptr);
    for (std::uint32_t v = 0; v < basis.vertex_count; v++)
        for (int k = 0; k < 3; k++) {
            const char *rest = reinterpret_cast<const char *>(basis.rest) + v * basis.rest_vertex_stride + 4 * k;
            float x;
            std::memcpy(&x, rest, 4);
            for (std::uint32_t i = 0; i < basis.reduced_dim; i++) {
                float u;
                std::memcpy(&u, reinterpret_cast<const char *>(basis.basis) + v * basis.basis_vertex_stride + i * basis.basis_mode_stride + 4 * k, 4);
                x += u * q[i];
            }
            CHECK(x == wrapped[3 * v + k]);
        }

    // The render mesh, frames and hits through the wrapper.
    CHECK(portrait.primitive_count() == 2);
    auto first = portrait.primitive_at(0).value(), second = portrait.primitive_at(1).value();
    CHECK(first.first_vertex == 0 && first.vertex_count + second.vertex_count == portrait.vertex_count() && second.material == 1);
    CHECK(portrait.primitive_at(2).code() == QV_ERROR_OUT_OF_RANGE);
    auto skin = portrait.material_name(0).value();
    CHECK(skin.size() == 4 && std::memcmp(skin.data(), "skin", 4) == 0);
    CHECK(portrait.attribute_of(QV_ATTRIBUTE_TEXCOORD, 1).value().components == 2);
    CHECK(portrait.attribute_of(QV_ATTRIBUTE_TEXCOORD, 2).code() == QV_ERROR_OUT_OF_RANGE);
    CHECK(portrait.rings().value().vertex_count == portrait.vertex_count());
    {
        auto target = quaver::player::create(portrait).value();
        auto reference = quaver::player::create(portrait).value();
        auto l = portrait.landing_of(push).value();
        auto played = target.hit({l.center[0], l.center[1], l.center[2]}, {l.direction[0] * l.momentum, l.direction[1] * l.momentum, l.direction[2] * l.momentum});
        CHECK(played.ok() && played.value().excitation == push && played.value().mix_with == UINT32_MAX);
        CHECK(reference.excite(push) == QV_OK);
        CHECK(target.advance(0.1f) == QV_OK && reference.advance(0.1f) == QV_OK);
        std::vector<float> pt(n), pr(n), frame_normals(n);
        CHECK(target.positions(pt) == QV_OK && reference.positions(pr) == QV_OK);
        CHECK(std::memcmp(pt.data(), pr.data(), sizeof(float) * n) == 0);
        std::vector<float> frame_tangents(4 * std::size_t(portrait.vertex_count()));
        CHECK(target.frames(pt, frame_normals, frame_tangents) == QV_OK);
        CHECK(target.hit({1e4f, 1e4f, 1e4f}, {1.0f, 0.0f, 0.0f}).code() == QV_ERROR_NOT_FOUND);
    }

#if QUAVER_HPP_EXCEPTIONS
    bool thrown = false;
    try {
        quaver::throw_if_error(a.advance(std::nanf("")));
    } catch (const quaver::error &e) {
        thrown = e.code() == QV_ERROR_NOT_FINITE;
    }
    CHECK(thrown);
    std::printf("wrapper: all checks passed (exceptions on)\n");
#else
    std::printf("wrapper: all checks passed (exceptions off)\n");
#endif
    return 0;
}
