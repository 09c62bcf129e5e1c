/* WIP: being written */
#include "util.h"
