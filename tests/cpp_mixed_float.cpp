// Float and double in one C++ program: this translation unit is the float build (its own
// implementation), tests/cpp_mixed_double.cpp the double one and main. Linked with -flto
// -Wodr: the float build's names are distinct (elastorif_), so there is no one-definition clash.
#define ELASTORI_FLOAT
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#define MIXED_RUN run_float
#include "cpp_mixed_scene.h"
