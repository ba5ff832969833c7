/* A small SVG renderer for the examples (not part of the library): an orthographic view from a
   chosen azimuth and elevation, triangles shaded by a headlight and painted back to front,
   creases (mountain red, valley blue), bending edges light, the boundary dark; supports as red
   circles with their reactions as segments, and polylines (trajectories). Several views side
   by side make one picture. */
#ifndef ELASTORI_RENDER_H
#define ELASTORI_RENDER_H
#include "../elastori.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

typedef struct render_view {
    const elastori_model *m;
    const char *caption;
    double azimuth_deg, elevation_deg;
    double reaction_scale;     /* length per unit force, 0: auto */
    const double *paths;       /* npaths polylines of path_len points (3 each), drawn in red */
    int npaths, path_len;
    const char *reaction_color; /* default red */
} render_view;

typedef struct render_tri {
    double depth;
    int t;
} render_tri;

static int render__cmp(const void *a, const void *b) {
    double x = ((const render_tri *)a)->depth, y = ((const render_tri *)b)->depth;
    return x < y ? -1 : x > y;
}

static void render__project(const render_view *v, const double *p, double *out) {
    double az = v->azimuth_deg * 3.14159265358979 / 180, el = v->elevation_deg * 3.14159265358979 / 180;
    double x = p[0] * cos(az) - p[1] * sin(az), y = p[0] * sin(az) + p[1] * cos(az), z = p[2];
    out[0] = x;
    out[1] = -(y * sin(el) + z * cos(el)); /* screen y grows downwards */
    out[2] = y * cos(el) - z * sin(el);    /* depth: larger is further */
}

/* Writes the views into one SVG, each in a cell of cell_w x cell_h pixels. Returns 0 on success. */
static inline int render_svg(const char *path, const char *title, const render_view *views, int nviews, int cell_w, int cell_h) {
    FILE *f = fopen(path, "w");
    int vi;
    if (!f) return 1;
    fprintf(f, "<svg xmlns='http://www.w3.org/2000/svg' width='%d' height='%d' font-family='sans-serif' font-size='12'>\n", cell_w * nviews,
            cell_h + 30);
    fprintf(f, "<rect width='100%%' height='100%%' fill='white'/>\n<text x='8' y='18' font-size='14'>%s</text>\n", title);
    for (vi = 0; vi < nviews; ++vi) {
        const render_view *v = &views[vi];
        const elastori_model *m = v->m;
        int nv = elastori_vertex_count(m), ne = elastori_edge_count(m), nt = elastori_triangle_count(m), i, k;
        const int *tri = elastori_triangles(m);
        elastori_real *x = (elastori_real *)malloc(sizeof(elastori_real) * 3 * (size_t)nv);
        elastori_real *R = (elastori_real *)malloc(sizeof(elastori_real) * 3 * (size_t)nv);
        elastori_real *ang = (elastori_real *)malloc(sizeof(elastori_real) * (size_t)ne);
        double *P = (double *)malloc(sizeof(double) * 3 * (size_t)nv), lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300}, s, ox, oy;
        double rmax = 0, diag, rs;
        render_tri *order = (render_tri *)malloc(sizeof(render_tri) * (size_t)nt);
        elastori_get_positions(m, x);
        elastori_get_reactions(m, R);
        elastori_get_fold_angles(m, ang);
        for (i = 0; i < nv; ++i) {
            double p[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
            render__project(v, p, P + 3 * i);
            for (k = 0; k < 2; ++k) { if (P[3 * i + k] < lo[k]) lo[k] = P[3 * i + k]; if (P[3 * i + k] > hi[k]) hi[k] = P[3 * i + k]; }
        }
        for (i = 0; i < v->npaths * v->path_len; ++i) {
            double q[3];
            render__project(v, v->paths + 3 * i, q);
            for (k = 0; k < 2; ++k) { if (q[k] < lo[k]) lo[k] = q[k]; if (q[k] > hi[k]) hi[k] = q[k]; }
        }
        diag = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]));
        for (i = 0; i < nv; ++i)
            if (elastori_is_support(m, i)) {
                double r = sqrt(R[3 * i] * R[3 * i] + R[3 * i + 1] * R[3 * i + 1] + R[3 * i + 2] * R[3 * i + 2]);
                if (r > rmax) rmax = r;
            }
        rs = v->reaction_scale > 0 ? v->reaction_scale : (rmax > 0 ? 0.12 * diag / rmax : 0);
        for (i = 0; i < nv; ++i) { /* the reaction segments stay in the picture */
            double tip[3], q[3];
            if (!elastori_is_support(m, i)) continue;
            for (k = 0; k < 3; ++k) tip[k] = x[3 * i + k] + rs * R[3 * i + k];
            render__project(v, tip, q);
            for (k = 0; k < 2; ++k) { if (q[k] < lo[k]) lo[k] = q[k]; if (q[k] > hi[k]) hi[k] = q[k]; }
        }
        s = fmin((cell_w - 40) / (hi[0] - lo[0] + 1e-12), (cell_h - 50) / (hi[1] - lo[1] + 1e-12));
        ox = vi * cell_w + 20 + ((cell_w - 40) - s * (hi[0] - lo[0])) / 2 - s * lo[0];
        oy = 30 + ((cell_h - 50) - s * (hi[1] - lo[1])) / 2 - s * lo[1];
        for (i = 0; i < nt; ++i) {
            order[i].t = i;
            order[i].depth = -(P[3 * tri[3 * i] + 2] + P[3 * tri[3 * i + 1] + 2] + P[3 * tri[3 * i + 2] + 2]);
        }
        qsort(order, (size_t)nt, sizeof *order, render__cmp);
        for (i = 0; i < nt; ++i) {
            const int *t = tri + 3 * order[i].t;
            const double *a = P + 3 * t[0], *b = P + 3 * t[1], *c = P + 3 * t[2];
            double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2], wx = c[0] - a[0], wy = c[1] - a[1], wz = c[2] - a[2];
            double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx, nn = sqrt(nx * nx + ny * ny + nz * nz) + 1e-300;
            double lit = fabs(0.35 * nx - 0.45 * ny - 0.82 * nz) / nn; /* light from the viewer, up-left */
            int g = (int)(150 + 95 * lit), front = nz < 0;
            fprintf(f, "<polygon points='%.1f,%.1f %.1f,%.1f %.1f,%.1f' fill='rgb(%d,%d,%d)' stroke='rgb(%d,%d,%d)' stroke-width='0.4'/>\n",
                    ox + s * a[0], oy + s * a[1], ox + s * b[0], oy + s * b[1], ox + s * c[0], oy + s * c[1], front ? g - 20 : g,
                    front ? g - 5 : g, front ? g + 5 : g - 25, front ? g - 20 : g, front ? g - 5 : g, front ? g + 5 : g - 25);
        }
        for (i = 0; i < ne; ++i) {
            int u, w;
            elastori_edge_kind kind;
            const char *col = "#555";
            double width = 1.2;
            elastori_edge_info(m, i, &u, &w, &kind, NULL, NULL);
            if (kind == ELASTORI_EDGE_BENDING || kind == ELASTORI_EDGE_RIGID) { col = "#9a9a9a"; width = 0.5; }
            else if (kind == ELASTORI_EDGE_CREASE) { col = ang[i] < 0 ? "#c0392b" : "#2e5cb8"; width = 1.0; }
            else if (kind == ELASTORI_EDGE_BOUNDARY) { col = "#222"; width = 1.4; }
            fprintf(f, "<line x1='%.1f' y1='%.1f' x2='%.1f' y2='%.1f' stroke='%s' stroke-width='%.1f'/>\n", ox + s * P[3 * u],
                    oy + s * P[3 * u + 1], ox + s * P[3 * w], oy + s * P[3 * w + 1], col, width);
        }
        for (i = 0; i < v->npaths; ++i) {
            fprintf(f, "<polyline fill='none' stroke='#e02020' stroke-width='1.6' points='");
            for (k = 0; k < v->path_len; ++k) {
                double q[3];
                render__project(v, v->paths + 3 * ((size_t)i * v->path_len + k), q);
                fprintf(f, "%.1f,%.1f ", ox + s * q[0], oy + s * q[1]);
            }
            fprintf(f, "'/>\n");
        }
        for (i = 0; i < nv; ++i) {
            double tip[3], q[3];
            if (!elastori_is_support(m, i)) continue;
            for (k = 0; k < 3; ++k) tip[k] = x[3 * i + k] + rs * R[3 * i + k];
            render__project(v, tip, q);
            fprintf(f, "<line x1='%.1f' y1='%.1f' x2='%.1f' y2='%.1f' stroke='%s' stroke-width='2'/>\n", ox + s * P[3 * i],
                    oy + s * P[3 * i + 1], ox + s * q[0], oy + s * q[1], v->reaction_color ? v->reaction_color : "#e02020");
            fprintf(f, "<circle cx='%.1f' cy='%.1f' r='4.5' fill='none' stroke='#e02020' stroke-width='2'/>\n", ox + s * P[3 * i],
                    oy + s * P[3 * i + 1]);
        }
        if (v->caption)
            fprintf(f, "<text x='%d' y='%d' text-anchor='middle'>%s</text>\n", vi * cell_w + cell_w / 2, cell_h + 22, v->caption);
        free(x); free(R); free(ang); free(P); free(order);
    }
    fprintf(f, "</svg>\n");
    return fclose(f) != 0;
}

static int render__write_file(void *user, const char *bytes, size_t len) { return fwrite(bytes, 1, len, (FILE *)user) == len ? 0 : 1; }

/* FOLD and OBJ of a state beside the picture. */
static inline int render_save_state(elastori_model *m, const char *stem) {
    char path[512];
    FILE *f;
    int bad = 0;
    snprintf(path, sizeof path, "%s.fold", stem);
    if (!(f = fopen(path, "wb"))) return 1;
    bad |= elastori_fold_write(m, render__write_file, f, "elastori example") != ELASTORI_OK;
    bad |= fclose(f) != 0;
    snprintf(path, sizeof path, "%s.obj", stem);
    if (!(f = fopen(path, "wb"))) return 1;
    bad |= elastori_obj_write(m, render__write_file, f) != ELASTORI_OK;
    bad |= fclose(f) != 0;
    return bad;
}

#endif
