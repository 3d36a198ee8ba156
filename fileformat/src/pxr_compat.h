// The USD headers the shim needs, from either layout:
//  - a studio USD build (pxrConfig.cmake): <pxr/usd/sdf/...>, <pxr/base/tf/...>
//  - PyPI's per-library pxr-*-dev packages (the usd-core wheel path): <pxr/sdf/...>, <pxr/tf/...>
#pragma once

#if __has_include(<pxr/usd/sdf/fileFormat.h>)
#include <pxr/pxr.h>
#include <pxr/base/tf/diagnostic.h>
#include <pxr/base/tf/registryManager.h>
#include <pxr/base/tf/token.h>
#include <pxr/base/tf/type.h>
#include <pxr/usd/sdf/fileFormat.h>
PXR_NAMESPACE_USING_DIRECTIVE
#else
#include <pxr/sdf/fileFormat.h>
#include <pxr/tf/diagnostic.h>
#include <pxr/tf/registryManager.h>
#include <pxr/tf/token.h>
#include <pxr/tf/type.h>
using namespace PXR_NS;
#endif
