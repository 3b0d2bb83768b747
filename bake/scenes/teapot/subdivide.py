#!/usr/bin/env python3
"""Loop-subdivides a triangle OBJ (positions and faces only) N times.

    python3 bake/scenes/teapot/subdivide.py bake/tests/data/teapot.obj 2 > bake/scenes/teapot/teapot_8k.obj

Boundary and non-manifold edges take the crease rules, so an open surface (the teapot)
and its seams stay closed where they were.
"""
import sys
from collections import defaultdict


def read(path):
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append(tuple(float(x) for x in parts[1:4]))
            elif parts[0] == "f":
                corners = [int(p.split("/")[0]) - 1 for p in parts[1:]]
                for k in range(1, len(corners) - 1):
                    faces.append((corners[0], corners[k], corners[k + 1]))
    return vertices, faces


def loop(vertices, faces):
    opposite = defaultdict(list)  # edge -> the third corners of its faces
    neighbours = defaultdict(set)
    for a, b, c in faces:
        for u, v, w in ((a, b, c), (b, c, a), (c, a, b)):
            opposite[(min(u, v), max(u, v))].append(w)
            neighbours[u].update((v, w))
    crease = {e for e, o in opposite.items() if len(o) != 2}
    crease_neighbours = defaultdict(list)
    for u, v in crease:
        crease_neighbours[u].append(v)
        crease_neighbours[v].append(u)

    def mix(terms):
        return tuple(sum(w * vertices[i][k] for w, i in terms) for k in range(3))

    moved = []
    for i in range(len(vertices)):
        if i in crease_neighbours:
            c = crease_neighbours[i]
            moved.append(mix([(0.75, i)] + [(0.125, j) for j in c[:2]]) if len(c) == 2 else vertices[i])
        else:
            n = len(neighbours[i])
            beta = 3.0 / 16.0 if n == 3 else 3.0 / (8.0 * n)
            moved.append(mix([(1.0 - n * beta, i)] + [(beta, j) for j in neighbours[i]]))
    index = {}
    for e, o in opposite.items():
        index[e] = len(moved)
        if e in crease:
            moved.append(mix([(0.5, e[0]), (0.5, e[1])]))
        else:
            moved.append(mix([(0.375, e[0]), (0.375, e[1]), (0.125, o[0]), (0.125, o[1])]))
    out = []
    for a, b, c in faces:
        ab, bc, ca = (index[(min(u, v), max(u, v))] for u, v in ((a, b), (b, c), (c, a)))
        out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
    return moved, out


def main():
    vertices, faces = read(sys.argv[1])
    for _ in range(int(sys.argv[2])):
        vertices, faces = loop(vertices, faces)
    print(f"# {sys.argv[1]} Loop-subdivided {sys.argv[2]} times: {len(vertices)} vertices, {len(faces)} triangles")
    for v in vertices:
        print("v %.6f %.6f %.6f" % v)
    for f in faces:
        print("f %d %d %d" % tuple(i + 1 for i in f))


main()
