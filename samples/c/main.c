/* quaver sample (C99): load a portrait, excite it, write one OBJ per frame.
 *
 *   quaver_obj PORTRAIT.qvp OUT_DIR [FRAMES]
 *
 * The whole integration: read the bytes into 16-byte aligned memory, open them (this
 * validates every byte), put a player in memory you own, then per frame excite (when
 * the game says so), advance by the frame's dt and read positions and normals. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "quaver.h"

static void *read_portrait(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    *size = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    void *data = aligned_alloc(QV_PORTRAIT_ALIGNMENT, (*size + 15) / 16 * 16);
    if (data && fread(data, 1, *size, f) != *size) {
        free(data);
        data = NULL;
    }
    fclose(f);
    return data;
}

static int fail(const char *what, qv_status s) {
    fprintf(stderr, "%s: %s\n", what, qv_status_str(s));
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s PORTRAIT.qvp OUT_DIR [FRAMES]\n", argv[0]);
        return 2;
    }
    int frames = argc > 3 ? atoi(argv[3]) : 120;
    size_t size;
    void *bytes = read_portrait(argv[1], &size);
    if (!bytes) {
        perror(argv[1]);
        return 1;
    }

    const qv_portrait *portrait;
    qv_status s = qv_portrait_open(bytes, size, &portrait);
    if (s != QV_OK) return fail("qv_portrait_open", s);
    qv_portrait_info info;
    qv_portrait_get_info(portrait, &info);

    /* One player = one instance of the scene, in memory the caller owns. */
    size_t memory_size = qv_player_memory_size(portrait);
    void *memory = aligned_alloc(QV_PLAYER_ALIGNMENT, (memory_size + 15) / 16 * 16);
    qv_player *player;
    if ((s = qv_player_init(portrait, memory, memory_size, &player)) != QV_OK) return fail("qv_player_init", s);

    size_t n = 3 * (size_t)info.vertex_count;
    float *xyz = malloc(n * sizeof *xyz);
    float *normals = malloc(n * sizeof *normals);
    uint32_t *triangles = malloc((3 * (size_t)info.triangle_count + 1) * sizeof *triangles);
    if (info.triangle_count && (s = qv_portrait_triangles(portrait, triangles, 3 * (size_t)info.triangle_count)) != QV_OK)
        return fail("qv_portrait_triangles", s);

    for (int frame = 0; frame < frames; frame++) {
        /* The game decides when and how hard: here the next excitation every second, at
         * half, full and one and a half times its designed strength in turn (between the
         * baked strengths the player blends; outside their range it clamps). */
        static const float strengths[3] = {0.5f, 1.0f, 1.5f};
        if (frame % 60 == 0 &&
            (s = qv_player_excite_scaled(player, (uint32_t)(frame / 60) % info.excitation_count, strengths[(frame / 60) % 3])) != QV_OK)
            return fail("qv_player_excite_scaled", s);
        /* Half a second later a hit from in between the first two excitations (the demo's
         * push and flick: a diagonal kick), where they switch to the same force; otherwise
         * the player says QV_ERROR_OUT_OF_RANGE and nothing changes. */
        if (frame % 60 == 30 && info.excitation_count > 1 && (s = qv_player_excite_mix(player, 0, 1, 0.5f)) != QV_OK && s != QV_ERROR_OUT_OF_RANGE)
            return fail("qv_player_excite_mix", s);
        if ((s = qv_player_advance(player, 1.0f / 60.0f)) != QV_OK) return fail("qv_player_advance", s);
        if ((s = qv_player_positions(player, 0, info.vertex_count, xyz, n)) != QV_OK) return fail("qv_player_positions", s);
        int have_normals = info.has_normals && qv_player_normals(player, xyz, n, 0, info.vertex_count, normals, n) == QV_OK;

        char path[4096];
        snprintf(path, sizeof path, "%s/frame_%04d.obj", argv[2], frame);
        FILE *obj = fopen(path, "w");
        if (!obj) {
            perror(path);
            return 1;
        }
        for (size_t i = 0; i < n; i += 3) fprintf(obj, "v %.6f %.6f %.6f\n", xyz[i], xyz[i + 1], xyz[i + 2]);
        if (have_normals)
            for (size_t i = 0; i < n; i += 3) fprintf(obj, "vn %.6f %.6f %.6f\n", normals[i], normals[i + 1], normals[i + 2]);
        for (size_t t = 0; t < 3 * (size_t)info.triangle_count; t += 3) {
            unsigned a = triangles[t] + 1, b = triangles[t + 1] + 1, c = triangles[t + 2] + 1;
            if (have_normals) fprintf(obj, "f %u//%u %u//%u %u//%u\n", a, a, b, b, c, c);
            else fprintf(obj, "f %u %u %u\n", a, b, c);
        }
        fclose(obj);
    }
    qv_player_state st;
    qv_player_get_state(player, &st);
    printf("wrote %d frames of %u vertices and %u triangles to %s (at rest: %s)\n", frames, info.vertex_count, info.triangle_count,
           argv[2], st.at_rest ? "yes" : "no");
    free(triangles);
    free(normals);
    free(xyz);
    free(memory); /* a player needs no other cleanup */
    free(bytes);
    return 0;
}
