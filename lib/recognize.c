/* recognize.c - the paper's recognizer (filled in next). */
#include "internal.h"
