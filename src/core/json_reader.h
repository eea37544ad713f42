// The JSON reader is public API: include/ortholab/json_reader.h.
#pragma once

#include <ortholab/json_reader.h>
