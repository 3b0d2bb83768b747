// quaver sample (C++17): many instances of one portrait, updated from several threads.
//
//   quaver_crowd PORTRAIT.qvp [INSTANCES] [THREADS] [FRAMES]
//
// One portrait (read-only, shared by every thread), one quaver::player per instance.
// Each frame a thread updates its share of the instances: excite on that instance's own
// schedule, advance, bounds for culling, then the positions of all its instances in one
// batched call (quaver::player::positions_of reads the basis once for the batch) into
// one vertex buffer, instance after instance. Players are independent, so this needs no
// locks; the result is checked against the same frames run on one thread, one call per
// instance: bit for bit the same.
#include "quaver.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>
#include <vector>

namespace {

struct alignas(QV_PORTRAIT_ALIGNMENT) block {
    unsigned char bytes[QV_PORTRAIT_ALIGNMENT];
};

struct crowd {
    std::vector<quaver::player> players;
    std::vector<const quaver::player *> handles;
    std::vector<quaver::bounds> boxes;
    std::size_t stride = 0; // floats per instance in `positions`
    std::vector<float> positions;
};

// Instance i is hit by excitation (i + k) % E every (20 + i % 17) frames, at a strength
// between 0.5 and 1.5 times the designed one (clamped to what the portrait baked).
void update(crowd &c, std::size_t begin, std::size_t end, int frame, std::uint32_t excitations, bool batched) {
    for (std::size_t i = begin; i < end; i++) {
        quaver::player &p = c.players[i];
        int period = 20 + int(i % 17);
        float strength = 0.5f + float((i + std::size_t(frame / period)) % 11) / 10.0f;
        if (frame % period == 0) quaver::throw_if_error(p.excite_scaled(std::uint32_t(i + std::size_t(frame / period)) % excitations, strength));
        quaver::throw_if_error(p.advance(1.0f / 60.0f));
        auto box = p.box();
        if (box) c.boxes[i] = *box;
        if (!batched) quaver::throw_if_error(p.positions(quaver::span<float>(c.positions.data() + i * c.stride, c.stride)));
    }
    // The batch: at most QV_MAX_BATCH players a call.
    for (std::size_t i = begin; batched && i < end; i += QV_MAX_BATCH) {
        std::size_t n = std::min<std::size_t>(QV_MAX_BATCH, end - i);
        quaver::throw_if_error(quaver::player::positions_of(quaver::span<const quaver::player *const>(c.handles.data() + i, n),
                                                   quaver::span<float>(c.positions.data() + i * c.stride, n * c.stride), c.stride));
    }
}

crowd make_crowd(const quaver::portrait &portrait, std::size_t count) {
    crowd c;
    c.players.reserve(count);
    for (std::size_t i = 0; i < count; i++) c.players.push_back(quaver::player::create(portrait).value());
    for (const auto &p : c.players) c.handles.push_back(&p);
    c.boxes.resize(count);
    c.stride = 3 * std::size_t(portrait.vertex_count());
    c.positions.resize(count * c.stride);
    return c;
}

} // namespace

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s PORTRAIT.qvp [INSTANCES] [THREADS] [FRAMES]\n", argv[0]);
        return 2;
    }
    std::size_t instances = argc > 2 ? std::size_t(std::atoi(argv[2])) : 256;
    std::size_t threads = argc > 3 ? std::size_t(std::atoi(argv[3])) : 4;
    int frames = argc > 4 ? std::atoi(argv[4]) : 240;

    std::ifstream file(argv[1], std::ios::binary);
    std::vector<char> raw((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    std::vector<block> bytes((raw.size() + sizeof(block) - 1) / sizeof(block));
    std::memcpy(bytes.data(), raw.data(), raw.size());
    auto opened = quaver::portrait::open(bytes.data(), raw.size());
    if (!opened) {
        std::fprintf(stderr, "%s: %s\n", argv[1], quaver::describe(opened.code()));
        return 1;
    }
    const quaver::portrait portrait = opened.value();
    const std::uint32_t excitations = portrait.excitation_count();

    crowd many = make_crowd(portrait, instances);
    auto start = std::chrono::steady_clock::now();
    for (int frame = 0; frame < frames; frame++) {
        std::vector<std::thread> pool;
        for (std::size_t t = 0; t < threads; t++) {
            std::size_t begin = instances * t / threads, end = instances * (t + 1) / threads;
            pool.emplace_back(update, std::ref(many), begin, end, frame, excitations, true);
        }
        for (auto &th : pool) th.join();
    }
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    // The same frames on one thread, one positions call per instance, must give the same
    // bits: players share nothing, and the batch reconstructs each as its own call does.
    crowd reference = make_crowd(portrait, instances);
    auto single_start = std::chrono::steady_clock::now();
    for (int frame = 0; frame < frames; frame++) update(reference, 0, instances, frame, excitations, false);
    double single = std::chrono::duration<double>(std::chrono::steady_clock::now() - single_start).count();
    if (std::memcmp(many.positions.data(), reference.positions.data(), many.positions.size() * sizeof(float)) != 0) {
        std::fprintf(stderr, "the batched, threaded run differs from the single-threaded one\n");
        return 1;
    }
    std::printf("%zu instances x %d frames on %zu threads, batched: %.1f us per frame (all instances, threads started per frame); "
                "one thread, one call per instance: %.1f us per frame; identical\n",
                instances, frames, threads, 1e6 * seconds / frames, 1e6 * single / frames);
    return 0;
}
