// The controller contract is public API: include/ortholab/controller.h.
#pragma once

#include <ortholab/controller.h>
