// The page of `tumble view`, built into the CLI (cmake/embed_viewer.cmake): its HTML template,
// with the placeholders @TITLE@, @RUN@, @STATES@ and @SCRIPT@, and its script, src/viewer/viewer.js
// bundled with three.js.
#pragma once

#include <string_view>

namespace tumble::cli {

extern const std::string_view kViewerTemplate;
extern const std::string_view kViewerScript;

}  // namespace tumble::cli
