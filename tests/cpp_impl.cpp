// C++ translation unit 1 of 2: the implementation, compiled as C++.
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
