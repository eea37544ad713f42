// The binding helpers are public API: include/ortholab/binding.h.
#pragma once

#include <ortholab/binding.h>
