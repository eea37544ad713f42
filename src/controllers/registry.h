// The registry is public API: include/ortholab/registry.h. Plugins:
// controllers/plugins.h.
#pragma once

#include <ortholab/registry.h>
