/* libFuzzer harness for the FOLD reader and the model built from what it accepts:
   make fuzz (clang -fsanitize=fuzzer,address,undefined), seeds from ../shared/fold. */
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    elastori_fold fold;
    elastori_error err;
    elastori_model_desc desc = {0};
    elastori_model *m;
    int frame = size ? data[0] % 3 : 0;
    if (elastori_fold_read((const char *)data, size, frame, NULL, &fold, &err) != ELASTORI_OK) return 0;
    if (fold.vertex_count <= 2000 && elastori_fold_desc(&fold, 1, 1, &desc) == ELASTORI_OK &&
        elastori_model_create(&desc, NULL, &m, &err) == ELASTORI_OK) {
        elastori_info info;
        elastori_fold_apply(m, &fold);
        elastori_evaluate(m, NULL, &info);
        elastori_model_destroy(m);
    }
    elastori_fold_free(&fold);
    return 0;
}
