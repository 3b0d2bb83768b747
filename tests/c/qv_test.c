/* C-side tests of libquaver, driven by tests/c_abi.rs:
 *   qv_test batch PORTRAIT                      many players in one qv_players_positions
 *                                               call: each gets its own positions, and
 *                                               every argument error; the basis layout
 *   qv_test script PORTRAIT "e0 a0.016 p ..."  play a script, print positions (hex floats)
 *   qv_test errors PORTRAIT                     every error path through the C ABI
 *   qv_test prefixes PORTRAIT                   every truncated prefix, each in its own
 *                                               exact-sized allocation (for ASan)
 *   qv_test noalloc PORTRAIT                    with -Wl,--wrap=malloc,...: zero
 *                                               allocations from qv_portrait_open on
 *   qv_test hits PORTRAIT                       a hit at each excitation's landing plays
 *                                               the bits of qv_player_excite; hits out of
 *                                               reach change nothing
 * Exits 0 on success; prints the failing check otherwise. */
#include "quaver.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            exit(1);                                                             \
        }                                                                        \
    } while (0)

#define CHECK_STATUS(call, expected)                                             \
    do {                                                                         \
        qv_status s_ = (call);                                                   \
        if (s_ != (expected)) {                                                  \
            fprintf(stderr, "%s:%d: %s returned %u (%s), expected %s\n", __FILE__, \
                    __LINE__, #call, (unsigned)s_, qv_status_str(s_), #expected); \
            exit(1);                                                             \
        }                                                                        \
    } while (0)

/* Counting allocator hooks; only linked in when the test is built with --wrap. */
#ifdef QV_WRAP_ALLOC
static int counting = 0;
static long allocations = 0;
void *__real_malloc(size_t);
void *__real_calloc(size_t, size_t);
void *__real_realloc(void *, size_t);
void __real_free(void *);
void *__wrap_malloc(size_t n) { allocations += counting; return __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t m) { allocations += counting; return __real_calloc(n, m); }
void *__wrap_realloc(void *p, size_t n) { allocations += counting; return __real_realloc(p, n); }
void __wrap_free(void *p) { allocations += counting; __real_free(p); }
#endif

/* Reads a whole file into 16-byte aligned memory. */
static void *read_file(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    CHECK(f != NULL);
    CHECK(fseek(f, 0, SEEK_END) == 0);
    long n = ftell(f);
    CHECK(n > 0);
    rewind(f);
    void *data = aligned_alloc(QV_PORTRAIT_ALIGNMENT, ((size_t)n + 15) / 16 * 16);
    CHECK(data != NULL);
    CHECK(fread(data, 1, (size_t)n, f) == (size_t)n);
    fclose(f);
    *size = (size_t)n;
    return data;
}

static void *new_player(const qv_portrait *p, qv_player **player) {
    size_t size = qv_player_memory_size(p);
    CHECK(size > 0);
    void *memory = aligned_alloc(QV_PLAYER_ALIGNMENT, (size + 15) / 16 * 16);
    CHECK(memory != NULL);
    CHECK_STATUS(qv_player_init(p, memory, size, player), QV_OK);
    return memory;
}

/* Floats as their bit patterns, one line: compared bit for bit with the Rust player. */
static void print_bits(const float *values, size_t n) {
    for (size_t i = 0; i < n; i++) {
        uint32_t bits;
        memcpy(&bits, &values[i], sizeof bits);
        printf("%08x", (unsigned)bits);
    }
    printf("\n");
}

static int run_script(const char *path, const char *script) {
    size_t size;
    void *data = read_file(path, &size);
    const qv_portrait *p;
    CHECK_STATUS(qv_portrait_open(data, size, &p), QV_OK);
    qv_portrait_info info;
    CHECK_STATUS(qv_portrait_get_info(p, &info), QV_OK);
    qv_player *player;
    void *memory = new_player(p, &player);
    float *xyz = malloc(sizeof(float) * 3 * info.vertex_count);
    CHECK(xyz != NULL);
    const char *c = script;
    while (*c) {
        char *end;
        if (*c == ' ') {
            c++;
        } else if (*c == 'e') {
            unsigned long e = strtoul(c + 1, &end, 10);
            CHECK_STATUS(qv_player_excite(player, (uint32_t)e), QV_OK);
            c = end;
        } else if (*c == 's') {
            unsigned long e = strtoul(c + 1, &end, 10);
            CHECK(*end == 'x');
            float strength = strtof(end + 1, &end);
            CHECK_STATUS(qv_player_excite_scaled(player, (uint32_t)e, strength), QV_OK);
            c = end;
        } else if (*c == 'm') {
            unsigned long a = strtoul(c + 1, &end, 10);
            CHECK(*end == '/');
            unsigned long b = strtoul(end + 1, &end, 10);
            CHECK(*end == 'x');
            float weight = strtof(end + 1, &end);
            CHECK_STATUS(qv_player_excite_mix(player, (uint32_t)a, (uint32_t)b, weight), QV_OK);
            c = end;
        } else if (*c == 'a') {
            float dt = strtof(c + 1, &end);
            CHECK_STATUS(qv_player_advance(player, dt), QV_OK);
            c = end;
        } else if (*c == 'p' || *c == 'n') {
            size_t n = 3 * (size_t)info.vertex_count;
            if (*c == 'p') {
                CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, xyz, n), QV_OK);
            } else {
                CHECK_STATUS(qv_player_normals(player, NULL, 0, 0, info.vertex_count, xyz, n), QV_OK);
            }
            print_bits(xyz, n);
            c++;
        } else if (*c == 'b') {
            qv_bounds b;
            CHECK_STATUS(qv_player_bounds(player, &b), QV_OK);
            float corners[6] = {b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]};
            print_bits(corners, 6);
            c++;
        } else {
            fprintf(stderr, "bad script at '%s'\n", c);
            return 1;
        }
    }
    free(xyz);
    free(memory);
    free(data);
    return 0;
}

static int run_errors(const char *path) {
    size_t size;
    void *data = read_file(path, &size);
    const qv_portrait *p = NULL;

    /* Versions and status strings. */
    CHECK(qv_version() >> 22 == 0);
    CHECK(strcmp(qv_status_str(QV_OK), "ok") == 0);
    CHECK(qv_status_str(QV_ERROR_CHECKSUM) != NULL);
    CHECK(strcmp(qv_status_str(12345u), "unknown status") == 0);

    /* Opening: NULLs, misalignment, truncation, extra bytes, damage. */
    CHECK_STATUS(qv_portrait_open(NULL, size, &p), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_open(data, size, NULL), QV_ERROR_NULL_POINTER);
    unsigned char *shifted = aligned_alloc(16, size + 16);
    memcpy(shifted + 1, data, size);
    CHECK_STATUS(qv_portrait_open(shifted + 1, size, &p), QV_ERROR_MISALIGNED);
    CHECK(p == NULL); /* outputs untouched on failure */
    CHECK_STATUS(qv_portrait_open(data, size - 1, &p), QV_ERROR_TRUNCATED);
    memcpy(shifted, data, size);
    shifted[size / 2] ^= 0x10;
    CHECK_STATUS(qv_portrait_open(shifted, size, &p), QV_ERROR_CHECKSUM);
    free(shifted);
    CHECK_STATUS(qv_portrait_open(data, size, &p), QV_OK);
    CHECK(p != NULL);

    qv_portrait_info info;
    memset(&info, 0, sizeof info);
    CHECK_STATUS(qv_portrait_get_info(NULL, &info), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_get_info(p, NULL), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_get_info(p, &info), QV_OK);
    CHECK(info.vertex_count > 0 && info.reduced_dim > 0 && info.excitation_count > 0);

    /* Rest positions: short buffer leaves it untouched. */
    size_t n = 3 * (size_t)info.vertex_count;
    float *xyz = malloc(sizeof(float) * n);
    for (size_t i = 0; i < n; i++) xyz[i] = -7.0f;
    CHECK_STATUS(qv_portrait_rest_positions(p, xyz, n - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK(xyz[0] == -7.0f);
    CHECK_STATUS(qv_portrait_rest_positions(p, NULL, n), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_rest_positions(p, xyz, n), QV_OK);

    /* Names. */
    uint32_t index = 77;
    CHECK_STATUS(qv_portrait_find_excitation(p, "no such thing", &index), QV_ERROR_NOT_FOUND);
    CHECK(index == 77);
    CHECK_STATUS(qv_portrait_find_excitation(p, NULL, &index), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_find_excitation(p, "push0", &index), QV_OK);
    CHECK(index == 1);
    const char *name = NULL;
    size_t name_len = 0;
    CHECK_STATUS(qv_portrait_excitation_name(p, info.excitation_count, &name, &name_len), QV_ERROR_OUT_OF_RANGE);
    CHECK(name == NULL);
    CHECK_STATUS(qv_portrait_excitation_name(p, 1, NULL, &name_len), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_excitation_name(p, 1, &name, &name_len), QV_OK);
    CHECK(name_len == 5 && memcmp(name, "push0", 5) == 0);

    /* Player memory: NULL, too small, misaligned. */
    CHECK(qv_player_memory_size(NULL) == 0);
    size_t msize = qv_player_memory_size(p);
    unsigned char *memory = aligned_alloc(QV_PLAYER_ALIGNMENT, msize + 32);
    qv_player *player = NULL;
    CHECK_STATUS(qv_player_init(NULL, memory, msize, &player), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_init(p, NULL, msize, &player), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_init(p, memory, msize, NULL), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_init(p, memory, msize - 1, &player), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_init(p, memory + 4, msize, &player), QV_ERROR_MISALIGNED);
    CHECK(player == NULL);
    /* Memory that was never initialised is refused, not trusted. */
    memset(memory, 0xAB, msize);
    CHECK_STATUS(qv_player_advance((qv_player *)memory, 0.01f), QV_ERROR_BAD_PLAYER);
    CHECK_STATUS(qv_player_init(p, memory, msize, &player), QV_OK);

    /* Player calls: NULL, bad index, bad dt; state unchanged after each failure. */
    CHECK_STATUS(qv_player_excite(NULL, 0), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_excite(player, info.excitation_count), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_excite(player, 0), QV_OK);
    CHECK_STATUS(qv_player_advance(player, 0.05f), QV_OK);
    qv_player_state before, after;
    CHECK_STATUS(qv_player_get_state(player, &before), QV_OK);
    CHECK(before.at_rest == 0);
    float nan = strtof("nan", NULL), inf = strtof("inf", NULL);
    CHECK_STATUS(qv_player_advance(player, nan), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_advance(player, inf), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_advance(player, -inf), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_advance(player, -0.01f), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_advance(NULL, 0.01f), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_excite_scaled(player, 0, nan), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_excite_scaled(player, 0, inf), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_excite_scaled(player, 0, -1.0f), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_excite_scaled(player, info.excitation_count, 1.0f), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_excite_scaled(NULL, 0, 1.0f), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_excite_mix(player, 0, 0, nan), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_excite_mix(player, 0, info.excitation_count, 0.5f), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_excite_mix(NULL, 0, 0, 0.5f), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_excite_mix(player, 0, 1, 0.5f), QV_ERROR_OUT_OF_RANGE); /* two forces */
    CHECK_STATUS(qv_player_get_state(player, &after), QV_OK);
    CHECK(memcmp(&before, &after, sizeof before) == 0);
    float lowest = -7.0f, highest = -7.0f;
    CHECK_STATUS(qv_portrait_strength_range(p, info.excitation_count, &lowest, &highest), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_portrait_strength_range(p, 0, NULL, &highest), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_strength_range(NULL, 0, &lowest, &highest), QV_ERROR_NULL_POINTER);
    CHECK(lowest == -7.0f && highest == -7.0f);
    CHECK_STATUS(qv_portrait_strength_range(p, 0, &lowest, &highest), QV_OK);
    CHECK(lowest > 0.0f && lowest <= 1.0f && highest >= 1.0f);

    float q[64];
    CHECK(info.reduced_dim <= 64);
    q[0] = -7.0f;
    CHECK_STATUS(qv_player_reduced_state(player, q, info.reduced_dim - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK(q[0] == -7.0f);
    CHECK_STATUS(qv_player_reduced_state(player, q, info.reduced_dim), QV_OK);

    for (size_t i = 0; i < n; i++) xyz[i] = -7.0f;
    CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, xyz, n - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_positions(player, 1, info.vertex_count, xyz, n), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_positions(player, UINT32_MAX, 2, xyz, n), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, NULL, n), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_positions(player, 0, 1, (float *)((char *)xyz + 1), n - 1), QV_ERROR_MISALIGNED);
    CHECK(xyz[0] == -7.0f && xyz[n - 1] == -7.0f);
    CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, xyz, n), QV_OK);
    CHECK_STATUS(qv_player_positions(player, info.vertex_count, 0, xyz, 0), QV_OK);

    /* Normals: from this frame's positions or reconstructing their corners, the same
       unit vectors; bad ranges, short buffers and NULLs change nothing. */
    CHECK(info.has_normals == 1 && info.has_bounds == 1 && info.triangle_count > 0);
    uint32_t *indices = malloc(sizeof(uint32_t) * 3 * info.triangle_count);
    indices[0] = 77;
    CHECK_STATUS(qv_portrait_triangles(p, indices, 3 * (size_t)info.triangle_count - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK(indices[0] == 77);
    CHECK_STATUS(qv_portrait_triangles(NULL, indices, 3 * (size_t)info.triangle_count), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_triangles(p, indices, 3 * (size_t)info.triangle_count), QV_OK);
    for (uint32_t i = 0; i < 3 * info.triangle_count; i++) CHECK(indices[i] < info.vertex_count);
    free(indices);
    float *normals = malloc(sizeof(float) * n);
    float *own = malloc(sizeof(float) * n);
    CHECK_STATUS(qv_player_normals(player, xyz, n, 0, info.vertex_count, normals, n), QV_OK);
    CHECK_STATUS(qv_player_normals(player, NULL, 0, 0, info.vertex_count, own, n), QV_OK);
    for (size_t i = 0; i < n; i += 3) {
        float len = normals[i] * normals[i] + normals[i + 1] * normals[i + 1] + normals[i + 2] * normals[i + 2];
        CHECK(len > 0.9999f && len < 1.0001f);
        for (int a = 0; a < 3; a++) CHECK(fabsf(normals[i + a] - own[i + a]) < 1e-5f);
    }
    own[0] = -7.0f;
    CHECK_STATUS(qv_player_normals(player, NULL, 0, 1, info.vertex_count, own, n), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_normals(player, NULL, 0, 0, info.vertex_count, own, n - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_normals(player, xyz, n - 1, 0, 1, own, n), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_normals(player, NULL, 0, 0, 1, NULL, 3), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_normals(NULL, NULL, 0, 0, 1, own, 3), QV_ERROR_NULL_POINTER);
    CHECK(own[0] == -7.0f);
    free(own);
    free(normals);

    /* Bounds contain every vertex; NULL is refused. */
    qv_bounds box;
    CHECK_STATUS(qv_player_bounds(player, NULL), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_bounds(NULL, &box), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_bounds(player, &box), QV_OK);
    for (size_t i = 0; i < n; i += 3)
        for (int a = 0; a < 3; a++) CHECK(box.min[a] <= xyz[i + a] && xyz[i + a] <= box.max[a]);

    /* Radiance transfer: AO in [0, 1] and unit bent normals; AO alone is the AO channel;
       the stored layout with the player's coordinates gives the same AO; bad ranges,
       short buffers and NULLs change nothing. */
    qv_transfer_layout tl;
    CHECK_STATUS(qv_portrait_transfer(p, NULL), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_transfer(p, &tl), QV_OK);
    CHECK(tl.channels == 4 && tl.rank >= 1 && tl.rank <= 64 && tl.vertex_count == info.vertex_count);
    size_t tn = (size_t)tl.channels * info.vertex_count;
    float *shade = malloc(sizeof(float) * tn);
    float *ao = malloc(sizeof(float) * info.vertex_count);
    float coords[64];
    CHECK_STATUS(qv_player_transfer(player, 0, info.vertex_count, shade, tn), QV_OK);
    CHECK_STATUS(qv_player_ambient_occlusion(player, 0, info.vertex_count, ao, info.vertex_count), QV_OK);
    CHECK_STATUS(qv_player_transfer_coordinates(player, coords, 64), QV_OK);
    for (uint32_t v = 0; v < info.vertex_count; v++) {
        CHECK(ao[v] == shade[4 * v] && ao[v] >= 0.0f && ao[v] <= 1.0f);
        const float *b = shade + 4 * v + 1;
        float len = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        CHECK(len > 0.9999f && len < 1.0001f);
        float s = tl.rest[v];
        for (uint32_t i = 0; i < tl.rank; i++) s += tl.basis[(size_t)i * info.vertex_count + v] * coords[i];
        s = s < 0.0f ? 0.0f : (s > 1.0f ? 1.0f : s);
        CHECK(fabsf(s - ao[v]) < 1e-5f);
    }
    ao[0] = -7.0f;
    shade[0] = -7.0f;
    CHECK_STATUS(qv_player_ambient_occlusion(player, 1, info.vertex_count, ao, info.vertex_count), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_ambient_occlusion(player, 0, info.vertex_count, ao, info.vertex_count - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_transfer(player, 0, info.vertex_count, shade, tn - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_transfer(player, 0, 1, NULL, 4), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_transfer(NULL, 0, 1, shade, 4), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_player_transfer_coordinates(player, coords, tl.rank - 1), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK(ao[0] == -7.0f && shade[0] == -7.0f);
    free(ao);
    free(shade);

    /* The basis as a GPU would read it: p = p_rest + U q, by strides, equals positions. */
    qv_basis basis;
    CHECK_STATUS(qv_portrait_basis(NULL, &basis), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_basis(p, NULL), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_basis(p, &basis), QV_OK);
    CHECK(basis.element_type == QV_ELEMENT_F32 && basis.vertex_count == info.vertex_count && basis.reduced_dim == info.reduced_dim);
    CHECK(info.has_normal_basis == 1 && basis.normal_rest != NULL && basis.normal_basis != NULL);
    CHECK_STATUS(qv_player_reduced_state(player, q, info.reduced_dim), QV_OK);
    for (uint32_t v = 0; v < info.vertex_count; v++) {
        for (int a = 0; a < 3; a++) {
            const char *rest = (const char *)basis.rest + v * basis.rest_vertex_stride + 4 * a;
            float x = *(const float *)rest;
            for (uint32_t i = 0; i < info.reduced_dim; i++)
                x += *(const float *)((const char *)basis.basis + v * basis.basis_vertex_stride + i * basis.basis_mode_stride + 4 * a) * q[i];
            CHECK(x == xyz[3 * v + a]);
        }
    }

    /* Snapshot by memcpy, diverge, restore: the same future. */
    unsigned char *snapshot = aligned_alloc(QV_PLAYER_ALIGNMENT, msize + 32);
    memcpy(snapshot, memory, msize);
    CHECK_STATUS(qv_player_advance(player, 0.3f), QV_OK);
    float *later = malloc(sizeof(float) * n);
    CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, later, n), QV_OK);
    qv_player *restored = (qv_player *)snapshot;
    CHECK_STATUS(qv_player_advance(restored, 0.3f), QV_OK);
    CHECK_STATUS(qv_player_positions(restored, 0, info.vertex_count, xyz, n), QV_OK);
    CHECK(memcmp(xyz, later, sizeof(float) * n) == 0);

    /* Reset: back at rest, positions equal the rest positions. */
    CHECK_STATUS(qv_player_reset(player), QV_OK);
    CHECK_STATUS(qv_player_get_state(player, &after), QV_OK);
    CHECK(after.at_rest == 1 && after.irf == UINT32_MAX && after.force == 0);
    CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, xyz, n), QV_OK);
    CHECK_STATUS(qv_portrait_rest_positions(p, later, n), QV_OK);
    CHECK(memcmp(xyz, later, sizeof(float) * n) == 0);

    free(later);
    free(snapshot);
    free(memory);
    free(xyz);
    free(data);
    printf("errors: all checks passed\n");
    return 0;
}

static int run_prefixes(const char *path) {
    size_t size;
    void *data = read_file(path, &size);
    for (size_t len = 0; len < size; len++) {
        /* Exact size, so AddressSanitizer traps any read past the prefix. */
        void *copy = NULL;
        if (len) {
            CHECK(posix_memalign(&copy, QV_PORTRAIT_ALIGNMENT, len) == 0);
            memcpy(copy, data, len);
        }
        const qv_portrait *p = NULL;
        unsigned char empty[16] __attribute__((aligned(16)));
        qv_status s = qv_portrait_open(len ? copy : (void *)empty, len, &p);
        CHECK(s != QV_OK);
        CHECK(p == NULL);
        free(copy);
    }
    printf("prefixes: %zu truncated prefixes rejected\n", size);
    free(data);
    return 0;
}

#ifdef QV_WRAP_ALLOC
static int run_noalloc(const char *path) {
    size_t size;
    void *data = read_file(path, &size);
    qv_portrait_info info;
    static float xyz[3 * 100000], normals[3 * 100000], shade[4 * 100000];
    static unsigned char memory[1 << 16] __attribute__((aligned(16)));
    qv_bounds box;
    counting = 1;
    const qv_portrait *p;
    CHECK_STATUS(qv_portrait_open(data, size, &p), QV_OK);
    CHECK_STATUS(qv_portrait_get_info(p, &info), QV_OK);
    CHECK(qv_player_memory_size(p) <= sizeof memory && 3 * info.vertex_count <= 3 * 100000);
    qv_player *player;
    CHECK_STATUS(qv_player_init(p, memory, sizeof memory, &player), QV_OK);
    uint32_t index;
    CHECK_STATUS(qv_portrait_find_excitation(p, "poke0", &index), QV_OK);
    uint32_t other; /* under the same force as poke0 */
    CHECK_STATUS(qv_portrait_find_excitation(p, "tap0", &other), QV_OK);
    for (int frame = 0; frame < 2000; frame++) {
        if (frame % 40 == 0) CHECK_STATUS(qv_player_excite(player, (uint32_t)(frame / 40) % info.excitation_count), QV_OK);
        if (frame % 40 == 20) CHECK_STATUS(qv_player_excite_scaled(player, index, 0.25f * (float)(frame % 13)), QV_OK);
        if (frame % 40 == 30) CHECK_STATUS(qv_player_excite_mix(player, index, other, 0.1f * (float)(frame % 11)), QV_OK);
        CHECK_STATUS(qv_player_advance(player, frame % 7 == 0 ? 0.2f : 1.0f / 60.0f), QV_OK);
        CHECK_STATUS(qv_player_positions(player, 0, info.vertex_count, xyz, 3 * (size_t)info.vertex_count), QV_OK);
        CHECK_STATUS(qv_player_normals(player, xyz, 3 * (size_t)info.vertex_count, 0, info.vertex_count, normals, 3 * (size_t)info.vertex_count), QV_OK);
        CHECK_STATUS(qv_player_bounds(player, &box), QV_OK);
        CHECK_STATUS(qv_player_transfer(player, 0, info.vertex_count, shade, 4 * (size_t)info.vertex_count), QV_OK);
        CHECK_STATUS(qv_player_ambient_occlusion(player, 0, info.vertex_count, shade, (size_t)info.vertex_count), QV_OK);
        const qv_player *const two[2] = {player, player};
        CHECK_STATUS(qv_players_positions(two, 2, 0, info.vertex_count / 2, xyz, 3 * (size_t)info.vertex_count, 3 * (size_t)(info.vertex_count / 2)), QV_OK);
    }
    (void)qv_player_advance(player, -1.0f); /* error paths must not allocate either */
    (void)qv_portrait_open(data, size - 3, &p);
    CHECK_STATUS(qv_player_reset(player), QV_OK);
    counting = 0;
    CHECK(allocations == 0);
    printf("noalloc: 0 allocations in 2000 frames\n");
    free(data);
    return 0;
}
#endif

/* Positions of three players, batched against one call each, bit for bit; the batch's
 * argument errors; qv_portrait_basis_layout against the rest positions. */
static int run_batch(const char *path) {
    size_t size;
    void *data = read_file(path, &size);
    const qv_portrait *p;
    CHECK_STATUS(qv_portrait_open(data, size, &p), QV_OK);
    qv_portrait_info info;
    CHECK_STATUS(qv_portrait_get_info(p, &info), QV_OK);
    qv_player *players[3];
    void *memory[3];
    for (int k = 0; k < 3; k++) {
        memory[k] = new_player(p, &players[k]);
        CHECK_STATUS(qv_player_excite(players[k], (uint32_t)k % info.excitation_count), QV_OK);
        CHECK_STATUS(qv_player_advance(players[k], 0.01f * (float)(k + 1)), QV_OK);
    }
    size_t n = 3 * (size_t)info.vertex_count, stride = n + 3;
    float *batch = malloc(sizeof(float) * 3 * stride);
    float *alone = malloc(sizeof(float) * n);
    CHECK(batch != NULL && alone != NULL);
    const qv_player *const handles[3] = {players[0], players[1], players[2]};
    CHECK_STATUS(qv_players_positions(handles, 3, 0, info.vertex_count, batch, 3 * stride, stride), QV_OK);
    for (int k = 0; k < 3; k++) {
        CHECK_STATUS(qv_player_positions(players[k], 0, info.vertex_count, alone, n), QV_OK);
        CHECK(memcmp(alone, batch + (size_t)k * stride, sizeof(float) * n) == 0);
    }
    CHECK_STATUS(qv_players_positions(NULL, 3, 0, info.vertex_count, batch, 3 * stride, stride), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_players_positions(handles, 3, 0, info.vertex_count, NULL, 3 * stride, stride), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_players_positions(handles, 3, 0, info.vertex_count, batch, 3 * stride - 4, stride), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_players_positions(handles, 3, 0, info.vertex_count, batch, 3 * stride, n - 1), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_players_positions(handles, QV_MAX_BATCH + 1, 0, 1, batch, 3 * stride, stride), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_players_positions(handles, 3, 1, info.vertex_count, batch, 3 * stride, stride), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_players_positions(handles, 0, 0, info.vertex_count, batch, 0, stride), QV_OK);
    /* A player of another portrait (the same bytes copied elsewhere) in the batch. */
    void *copy = aligned_alloc(QV_PORTRAIT_ALIGNMENT, (size + 15) / 16 * 16);
    CHECK(copy != NULL);
    memcpy(copy, data, size);
    const qv_portrait *other;
    CHECK_STATUS(qv_portrait_open(copy, size, &other), QV_OK);
    qv_player *stranger;
    void *stranger_memory = new_player(other, &stranger);
    const qv_player *const mixed[2] = {players[0], stranger};
    CHECK_STATUS(qv_players_positions(mixed, 2, 0, info.vertex_count, batch, 3 * stride, stride), QV_ERROR_PORTRAIT_MISMATCH);
    CHECK(strcmp(qv_status_str(QV_ERROR_PORTRAIT_MISMATCH), "players of different portraits") == 0);
    /* The layout description points at the portrait's own rest positions. */
    qv_basis_layout layout;
    CHECK_STATUS(qv_portrait_basis_layout(p, &layout), QV_OK);
    CHECK(layout.vertex_count == info.vertex_count && layout.reduced_dim == info.reduced_dim && layout.rest_vertex_stride == 12);
    CHECK(layout.block >= 1 && layout.mode_stride > 0 && layout.axis_stride > 0);
    CHECK_STATUS(qv_portrait_rest_positions(p, alone, n), QV_OK);
    CHECK(memcmp(alone, layout.rest, sizeof(float) * n) == 0);
    CHECK_STATUS(qv_portrait_basis_layout(p, NULL), QV_ERROR_NULL_POINTER);
    free(stranger_memory);
    free(copy);
    for (int k = 0; k < 3; k++) free(memory[k]);
    free(batch);
    free(alone);
    free(data);
    printf("batch: ok\n");
    return 0;
}

/* Plays `frames` steps of `dt` on both players and checks their positions agree bit for
 * bit after every step. */
static void same_motion(qv_player *a, qv_player *b, uint32_t n, float *pa, float *pb) {
    for (int frame = 0; frame < 30; frame++) {
        CHECK_STATUS(qv_player_advance(a, 1.0f / 60.0f), QV_OK);
        CHECK_STATUS(qv_player_advance(b, 1.0f / 60.0f), QV_OK);
        CHECK_STATUS(qv_player_positions(a, 0, n, pa, 3 * (size_t)n), QV_OK);
        CHECK_STATUS(qv_player_positions(b, 0, n, pb, 3 * (size_t)n), QV_OK);
        CHECK(memcmp(pa, pb, sizeof(float) * 3 * n) == 0);
    }
}

static int run_hits(const char *path) {
    size_t size;
    void *data = read_file(path, &size);
    const qv_portrait *p;
    CHECK_STATUS(qv_portrait_open(data, size, &p), QV_OK);
    qv_portrait_info info;
    CHECK_STATUS(qv_portrait_get_info(p, &info), QV_OK);
    qv_player *hit, *excited;
    void *m1 = new_player(p, &hit), *m2 = new_player(p, &excited);
    size_t n = 3 * (size_t)info.vertex_count;
    float *pa = malloc(sizeof(float) * n), *pb = malloc(sizeof(float) * n);
    float q[1024], q_after[1024];
    CHECK(pa != NULL && pb != NULL && info.reduced_dim <= 1024);
    int played = 0;
    for (uint32_t e = 0; e < info.excitation_count; e++) {
        qv_landing l;
        CHECK_STATUS(qv_portrait_landing(p, e, &l), QV_OK);
        float lo, hi;
        CHECK_STATUS(qv_portrait_strength_range(p, e, &lo, &hi), QV_OK);
        const float impulse[3] = {l.direction[0] * l.momentum, l.direction[1] * l.momentum, l.direction[2] * l.momentum};
        qv_hit out;
        CHECK_STATUS(qv_player_hit(hit, l.center, 3, impulse, 3, &out), QV_OK);
        if (out.excitation != e || out.mix_with != UINT32_MAX) continue; /* a strength or mix level: its family's head plays */
        CHECK(out.strength == 1.0f || (out.strength >= lo && out.strength <= hi));
        CHECK_STATUS(qv_player_excite(excited, e), QV_OK);
        same_motion(hit, excited, info.vertex_count, pa, pb);
        played++;
    }
    CHECK(played > 0);
    /* Out of reach: far from every landing, and against every direction. */
    CHECK_STATUS(qv_player_reduced_state(hit, q, info.reduced_dim), QV_OK);
    qv_player_state before, after;
    CHECK_STATUS(qv_player_get_state(hit, &before), QV_OK);
    qv_hit untouched = {7u, 7u, 7.0f, 7.0f, 7.0f, 7.0f};
    const float far_away[3] = {1e4f, 1e4f, 1e4f}, push[3] = {1.0f, 0.0f, 0.0f};
    CHECK_STATUS(qv_player_hit(hit, far_away, 3, push, 3, &untouched), QV_ERROR_NOT_FOUND);
    qv_landing l0;
    CHECK_STATUS(qv_portrait_landing(p, 0, &l0), QV_OK);
    float against[3] = {0.0f, 0.0f, 0.0f};
    for (uint32_t e = 0; e < info.excitation_count; e++) {
        qv_landing l;
        CHECK_STATUS(qv_portrait_landing(p, e, &l), QV_OK);
        for (int k = 0; k < 3; k++) against[k] -= l.direction[k];
    }
    qv_status s = qv_player_hit(hit, l0.center, 3, against, 3, &untouched);
    CHECK(s == QV_ERROR_NOT_FOUND || s == QV_OK || s == QV_ERROR_OUT_OF_RANGE);
    if (s != QV_OK) {
        CHECK_STATUS(qv_player_get_state(hit, &after), QV_OK);
        CHECK(memcmp(&before, &after, sizeof before) == 0);
        CHECK_STATUS(qv_player_reduced_state(hit, q_after, info.reduced_dim), QV_OK);
        CHECK(memcmp(q, q_after, sizeof(float) * info.reduced_dim) == 0);
        CHECK(untouched.excitation == 7u && untouched.strength == 7.0f);
    }
    const float nan3[3] = {NAN, 0.0f, 0.0f}, zero3[3] = {0.0f, 0.0f, 0.0f};
    CHECK_STATUS(qv_player_hit(hit, nan3, 3, push, 3, &untouched), QV_ERROR_NOT_FINITE);
    CHECK_STATUS(qv_player_hit(hit, l0.center, 3, zero3, 3, &untouched), QV_ERROR_OUT_OF_RANGE);
    CHECK_STATUS(qv_player_hit(hit, l0.center, 2, push, 3, &untouched), QV_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(qv_player_hit(hit, NULL, 3, push, 3, &untouched), QV_ERROR_NULL_POINTER);
    CHECK_STATUS(qv_portrait_landing(p, info.excitation_count, &l0), QV_ERROR_OUT_OF_RANGE);
    free(pa);
    free(pb);
    free(m1);
    free(m2);
    free(data);
    printf("hits: %d excitations played as qv_player_excite\n", played);
    return 0;
}

int main(int argc, char **argv) {
    if (argc >= 3 && strcmp(argv[1], "hits") == 0) return run_hits(argv[2]);
    if (argc >= 4 && strcmp(argv[1], "script") == 0) return run_script(argv[2], argv[3]);
    if (argc >= 3 && strcmp(argv[1], "errors") == 0) return run_errors(argv[2]);
    if (argc >= 3 && strcmp(argv[1], "prefixes") == 0) return run_prefixes(argv[2]);
    if (argc >= 3 && strcmp(argv[1], "batch") == 0) return run_batch(argv[2]);
#ifdef QV_WRAP_ALLOC
    if (argc >= 3 && strcmp(argv[1], "noalloc") == 0) return run_noalloc(argv[2]);
#endif
    fprintf(stderr, "usage: qv_test script|errors|prefixes|batch|hits|noalloc PORTRAIT [SCRIPT]\n");
    return 2;
}
