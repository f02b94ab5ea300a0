#pragma once

// cpp-httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen's templates (Eigen names
// parameters `_res`). Include httplib through this header, after which the macro is gone.
//
// Debian's libcpp-httplib.so is built with CPPHTTPLIB_OPENSSL_SUPPORT, which adds members to
// its classes (the clients' certificate settings, Request::ssl): code compiled without it would
// disagree with the library on their layout. PkgConfig::HTTPLIB's flags define it.
#ifndef CPPHTTPLIB_OPENSSL_SUPPORT
#error "link PkgConfig::HTTPLIB (its flags define CPPHTTPLIB_OPENSSL_SUPPORT, as the .so was built)"
#endif
#include <httplib.h>
#undef _res
