/* Replays a script recorded by the browser demo (window.elastoriDemo.script()) through the same
   interface compiled natively, and prints the final state, so that a test can compare what the
   page showed with what a host build of the library computes for the same drag.
     usage: replay SCRIPT [FOLD_DIR]     output: one line per support "s v x y z rx ry rz",
                                         then one line per vertex "x v x y z"
   Script lines: "scene KIND M N", "fold NAME" (read from FOLD_DIR), "support V", "anchor V"
   (toggles), "drag V X Y Z", "clear", "step", "foldto P". */
#include "elastori_web.c"
#include <stdio.h>

static int replay_fold(const char *dir, const char *name) {
    char path[1024];
    FILE *fp;
    long len;
    char *text;
    int rc;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    fp = fopen(path, "rb");
    if (!fp || fseek(fp, 0, SEEK_END) != 0 || (len = ftell(fp)) < 0 || fseek(fp, 0, SEEK_SET) != 0) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        if (fp) fclose(fp);
        return 1;
    }
    text = (char *)malloc((size_t)len + 1);
    if (!text || fread(text, 1, (size_t)len, fp) != (size_t)len) { fclose(fp); free(text); return 1; }
    fclose(fp);
    rc = web_load_fold(text, (int)len);
    free(text);
    return rc;
}

int main(int argc, char **argv) {
    FILE *fp;
    char line[512];
    int lineno = 0, v, nv;
    if (argc < 2 || !(fp = fopen(argv[1], "r"))) {
        fprintf(stderr, "usage: replay SCRIPT [FOLD_DIR]\n");
        return 2;
    }
    while (fgets(line, sizeof line, fp)) {
        int a, b, c, rc = 0;
        double x, y, z;
        char name[512];
        ++lineno;
        if (sscanf(line, "scene %d %d %d", &a, &b, &c) == 3) rc = web_load_scene(a, b, c);
        else if (sscanf(line, "foldto %lf", &x) == 1) rc = web_fold_to(x) < 0;
        else if (sscanf(line, "fold %511s", name) == 1) rc = replay_fold(argc > 2 ? argv[2] : ".", name);
        else if (sscanf(line, "support %d", &a) == 1) rc = web_toggle_support(a);
        else if (sscanf(line, "anchor %d", &a) == 1) rc = web_toggle_anchor(a);
        else if (sscanf(line, "drag %d %lf %lf %lf", &a, &x, &y, &z) == 4) rc = web_set_drag(a, x, y, z);
        else if (strncmp(line, "clear", 5) == 0) web_clear_drags();
        else if (strncmp(line, "step", 4) == 0) rc = web_step() < 0;
        else if (line[0] != '\n' && line[0] != '#') rc = 1;
        if (rc) {
            fprintf(stderr, "replay: line %d: %s (%s)\n", lineno, line, web_error());
            return 1;
        }
    }
    fclose(fp);
    nv = web_vertex_count();
    for (v = 0; v < nv; ++v)
        if (web_is_support(v))
            printf("s %d %.17g %.17g %.17g %.17g %.17g %.17g\n", v, web.positions[3 * v], web.positions[3 * v + 1],
                   web.positions[3 * v + 2], web.reactions[3 * v], web.reactions[3 * v + 1], web.reactions[3 * v + 2]);
    for (v = 0; v < nv; ++v)
        printf("x %d %.17g %.17g %.17g\n", v, web.positions[3 * v], web.positions[3 * v + 1], web.positions[3 * v + 2]);
    printf("residual %.3g status %d\n", web_info(10), (int)web_info(0));
    return 0;
}
