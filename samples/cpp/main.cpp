// quaver sample (C++17): many instances of one portrait, updated from several threads.
//
//   quaver_crowd PORTRAIT.qvp [INSTANCES] [THREADS] [FRAMES]
//
// One portrait (read-only, shared by every thread), one quaver::player per instance.
// Each frame a thread updates its share of the instances: excite on that instance's own
// schedule, advance, positions into the instance's vertex buffer, bounds for culling.
// Players are independent, so this needs no locks; the result is checked against the
// same frames run on one thread: bit for bit the same.
#include "quaver.hpp"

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

struct instance {
    quaver::player player;
    std::vector<float> positions;
    quaver::bounds box{};
};

// Instance i is hit by excitation (i + k) % E every (20 + i % 17) frames.
void update(std::vector<instance> &crowd, std::size_t begin, std::size_t end, int frame, std::uint32_t excitations) {
    for (std::size_t i = begin; i < end; i++) {
        instance &in = crowd[i];
        int period = 20 + int(i % 17);
        if (frame % period == 0) quaver::check(in.player.excite(std::uint32_t(i + std::size_t(frame / period)) % excitations));
        quaver::check(in.player.advance(1.0f / 60.0f));
        quaver::check(in.player.positions(in.positions));
        auto box = in.player.box();
        if (box) in.box = *box;
    }
}

std::vector<instance> make_crowd(const quaver::portrait &portrait, std::size_t count) {
    std::vector<instance> crowd;
    crowd.reserve(count);
    for (std::size_t i = 0; i < count; i++)
        crowd.push_back({quaver::player::create(portrait).value(), std::vector<float>(3 * std::size_t(portrait.vertex_count())), {}});
    return crowd;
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

    std::vector<instance> crowd = make_crowd(portrait, instances);
    auto start = std::chrono::steady_clock::now();
    for (int frame = 0; frame < frames; frame++) {
        std::vector<std::thread> pool;
        for (std::size_t t = 0; t < threads; t++) {
            std::size_t begin = instances * t / threads, end = instances * (t + 1) / threads;
            pool.emplace_back(update, std::ref(crowd), begin, end, frame, excitations);
        }
        for (auto &th : pool) th.join();
    }
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    // The same frames on one thread must give the same bits: players share nothing.
    std::vector<instance> reference = make_crowd(portrait, instances);
    for (int frame = 0; frame < frames; frame++) update(reference, 0, instances, frame, excitations);
    for (std::size_t i = 0; i < instances; i++) {
        if (std::memcmp(crowd[i].positions.data(), reference[i].positions.data(), crowd[i].positions.size() * sizeof(float)) != 0) {
            std::fprintf(stderr, "instance %zu differs from the single-threaded run\n", i);
            return 1;
        }
    }
    std::printf("%zu instances x %d frames on %zu threads: %.1f us per frame (all instances, threads started per frame), "
                "identical to one thread\n",
                instances, frames, threads, 1e6 * seconds / frames);
    return 0;
}
