#pragma once

// cpp-httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen's templates (Eigen names
// parameters `_res`). Include httplib through this header, after which the macro is gone.
#include <httplib.h>
#undef _res
