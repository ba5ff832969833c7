/* Paper Fig. 8: an elastic fan with a point crease at its centre. A half disc meshed along its
   rulings (every interior edge bends, stiffness 1) is pinned at the centre and at the two ends
   of its arc, the arc's ends also anchored (held where they are), so that the sheet is held bent
   between them. The flat fan is a bifurcation point (every hinge at 0), so the example starts
   from an exact isometric state next to it: the polyhedral cone on which consecutive rulings
   keep their angle, a one-parameter family (the cone's half-angle) of states with every length
   exact. From there Newton finds the equilibrium on the pins, and moving the anchors towards
   each other frame by frame curls the fan into a deeper cone around its point crease.
   Degrees of freedom: 3 per support minus 3 per anchor, nullity 3 * 3 - 3 * 2 = 3 (checked).
   Measured: from shallower cones (half-angle 65 to 80 degrees, arc ends 1.79 to 1.93 apart) the
   equilibrium is nearly singular (nullity 4 to 7 there) and Newton stalls at residuals of 1e-7
   to 1e-6; from 60 degrees (1.68 apart) it converges to 1e-13. */
#include "common.h"

#define RULINGS 12
#define RINGS 6

/* the fan's rest state rolled onto a cone of half-angle alpha around -z, apex at the centre */
static void fan_on_cone(elastori_model *m, double alpha) {
    const double span = 3.14159265358979323846, dtheta = span / RULINGS;
    double cdphi = (cos(dtheta) - cos(alpha) * cos(alpha)) / (sin(alpha) * sin(alpha)), dphi = acos(cdphi);
    elastori_real x[3 * (1 + RINGS * (RULINGS + 1))];
    int r, k;
    x[0] = x[1] = x[2] = 0;
    for (r = 1; r <= RINGS; ++r)
        for (k = 0; k <= RULINGS; ++k) {
            double rad = (double)r / RINGS, phi = (k - RULINGS / 2.0) * dphi;
            elastori_real *p = x + 3 * (1 + (r - 1) * (RULINGS + 1) + k);
            p[0] = (elastori_real)(rad * sin(alpha) * cos(phi));
            p[1] = (elastori_real)(rad * sin(alpha) * sin(phi));
            p[2] = (elastori_real)(-rad * cos(alpha));
        }
    elastori_set_positions(m, x);
}

static double gap_of(const elastori_model *m, const int *pins) {
    elastori_real x[3 * (1 + RINGS * (RULINGS + 1))];
    int k;
    double g = 0;
    elastori_get_positions(m, x);
    for (k = 0; k < 3; ++k) g += (double)((x[3 * pins[1] + k] - x[3 * pins[2] + k]) * (x[3 * pins[1] + k] - x[3 * pins[2] + k]));
    return sqrt(g);
}

/* the fan on a cone, pinned at the centre and the arc's ends, the ends anchored where they are */
static elastori_model *pinned_fan(example *ex, double alpha, const int *pins) {
    elastori_scene_params p = {.kind = ELASTORI_SCENE_FAN, .m = RULINGS, .n = RINGS};
    elastori_model *m = example_scene(ex, p, NULL);
    elastori_real x[3 * (1 + RINGS * (RULINGS + 1))];
    elastori_info info;
    int k;
    fan_on_cone(m, alpha);
    elastori_get_positions(m, x);
    for (k = 0; k < 3; ++k) elastori_set_support(m, pins[k], 1);
    for (k = 1; k < 3; ++k) elastori_set_anchor(m, pins[k], x + 3 * pins[k]);
    for (k = 0; k < 30 && (k == 0 || info.status != ELASTORI_STATUS_CONVERGED); ++k)
        elastori_step(m, NULL, &info); /* Newton to the nearest equilibrium */
    return m;
}

/* moves the two anchors towards each other by `share` of their distance over `frames` frames */
static void close_arc(elastori_model *m, const int *pins, double share, int frames) {
    elastori_real x[3 * (1 + RINGS * (RULINGS + 1))], p0[6], t[3];
    elastori_info info;
    int f, k;
    elastori_get_positions(m, x);
    for (k = 0; k < 3; ++k) { p0[k] = x[3 * pins[1] + k]; p0[3 + k] = x[3 * pins[2] + k]; }
    for (f = 1; f <= frames; ++f) {
        double s = share * f / frames / 2;
        for (k = 0; k < 3; ++k) t[k] = p0[k] + (elastori_real)(s * (double)(p0[3 + k] - p0[k]));
        elastori_set_anchor(m, pins[1], t);
        for (k = 0; k < 3; ++k) t[k] = p0[3 + k] + (elastori_real)(s * (double)(p0[k] - p0[3 + k]));
        elastori_set_anchor(m, pins[2], t);
        elastori_step(m, NULL, &info);
    }
    for (f = 0; f < 4; ++f) elastori_step(m, NULL, &info);
}

int main(int argc, char **argv) {
    example ex;
    const int outer0 = 1 + (RINGS - 1) * (RULINGS + 1), pins[3] = {0, outer0, outer0 + RULINGS};
    elastori_model *a, *b;
    render_view views[2];
    char svg[512];
    double gap0, gap1;
    example_init(&ex, argc, argv);
    printf("Fig. 8: fan of %d rulings and %d rings (half disc, radius 1), point crease at the centre, pinned there and at the arc's ends\n",
           RULINGS, RINGS);
    a = pinned_fan(&ex, 60 * 3.14159265358979323846 / 180, pins);
    gap0 = gap_of(a, pins);
    printf("  arc ends anchored %.3f apart (2 when flat)\n", gap0);
    example_check(&ex, a, "a shallow cone held between its ends", 3);
    b = pinned_fan(&ex, 60 * 3.14159265358979323846 / 180, pins);
    close_arc(b, pins, 0.3, ex.fast ? 10 : 30);
    gap1 = gap_of(b, pins);
    printf("  arc ends moved to %.3f apart\n", gap1);
    example_check(&ex, b, "arc ends moved in: a deeper cone", 3);
    if (!(gap1 < 0.75 * gap0)) { printf("  FAILED: the arc's ends did not come together\n"); ex.failed = 1; }
    memset(views, 0, sizeof views);
    views[0].m = a; views[0].caption = "settled on its pins"; views[0].azimuth_deg = -60; views[0].elevation_deg = 30;
    views[1].m = b; views[1].caption = "arc ends pulled in"; views[1].azimuth_deg = -60; views[1].elevation_deg = 30;
    example_svg(&ex, "fig8_fan", "Fig. 8: fan with a point crease", views, 2, svg, sizeof svg);
    example_save(&ex, b, "fig8_fan");
    elastori_model_destroy(a);
    elastori_model_destroy(b);
    return example_finish(&ex, svg);
}
