#pragma once
/// @file
/// skinwbc_wbo's floating-base mode (`mode = floating_base`): Yamane's
/// tracking controller for the humanoid. See floating_base_node.cc.
#include "components/runtime/node.h"

namespace skinwbc::wbo {
/// Runs the mode on `node` until shutdown; reads its own parameters
/// (`mode` has been read by the caller).
void run_floating_base(runtime::Node& node);
}  // namespace skinwbc::wbo
