#pragma once
/// @file
/// The measured FRF matrix under the names the file readers and writers have always used:
/// io::FrfMatrix, io::ChannelInfo, io::FunctionType and their functions are those of
/// lti/frf_matrix.h, where the type lives so that identification can take it without depending
/// on the file formats.

#include "metabeam/lti/frf_matrix.h"

namespace metabeam::io {

using lti::ChannelInfo;
using lti::FrfMatrix;
using lti::FunctionType;
using lti::FunctionTypeFromString;
using lti::SelectChannels;
using lti::ToString;

}  // namespace metabeam::io
