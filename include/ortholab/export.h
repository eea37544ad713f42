// What libortholab.so exports. The library is built with hidden symbol
// visibility (CMakeLists.txt); ORTHOLAB_API marks the public API, the only
// symbols a plugin or an SDK user may link against. The executable and the
// tests link the same objects statically and see everything.
#pragma once

#define ORTHOLAB_API __attribute__((visibility("default")))
// A member of an exported class that is not public API (a constructor only
// the library calls).
#define ORTHOLAB_HIDDEN __attribute__((visibility("hidden")))
