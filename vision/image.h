#pragma once

#include "core/image.h"

// Vision's names for the images of core/image.h (one type for every layer): camera frames and
// template images as plain 8-bit gray pixels, row-major, top row first. Continuous pixel
// coordinates as docs/DESIGN.md section 3: pixel (u, v) covers [u, u+1) x [v, v+1), its centre
// is (u+0.5, v+0.5).
namespace posedb::vision {

// An owned 8-bit gray image.
using GrayImage = core::GrayImage;

// A borrowed 8-bit gray image (a decoded frame, a raw request body): valid while its owner is.
using GrayView = core::GrayView;

// A 16-bit gray image (height maps: 0.01 mm per unit).
using Gray16Image = core::Gray16Image;

}  // namespace posedb::vision
