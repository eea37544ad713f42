// The binding helpers are public API: include/ortholab/binding.h.
#pragma once

#include <ortholab/binding.h>

namespace ortholab {

// Id of the hinge or slide joint `name` of `m`; InputError at `field` (a
// path relative to the controller's spec) when there is none or it has
// more than one dof.
int BindScalarJoint(const mjModel* m, const std::string& name,
                    const std::string& field);

}  // namespace ortholab
