// Plant is public API: include/ortholab/plant.h.
#pragma once

#include <ortholab/plant.h>
