#pragma once
// Exact binary forms of the geometry and OpenCV types the map holds, for
// checkpoints (see core/binary_io.h). Readers throw InputError naming the
// file on a corrupt record.
#include <opencv2/core.hpp>
#include <vector>

#include "hdpv/core/binary_io.h"
#include "hdpv/core/ids.h"
#include "hdpv/geometry/rigid3.h"
#include "hdpv/geometry/sim3.h"

namespace hdpv::mapping {

void WriteRigid(core::BinaryWriter* w, const geometry::Rigid3d& t);
geometry::Rigid3d ReadRigid(core::BinaryReader* r);
void WriteSim3(core::BinaryWriter* w, const geometry::Sim3d& s);
geometry::Sim3d ReadSim3(core::BinaryReader* r);
// Any continuous-able cv::Mat of up to 4 dimensions' worth of rows x cols.
void WriteMat(core::BinaryWriter* w, const cv::Mat& m);
cv::Mat ReadMat(core::BinaryReader* r);

template <class Tag>
void WriteId(core::BinaryWriter* w, Id<Tag> id) {
  w->Pod(id.value);
}
template <class IdT>
IdT ReadId(core::BinaryReader* r) {
  return IdT(r->Pod<typename IdT::value_type>());
}
template <class IdT>
void WriteIds(core::BinaryWriter* w, const std::vector<IdT>& ids) {
  w->Size(ids.size());
  for (const IdT id : ids) WriteId(w, id);
}
template <class IdT>
std::vector<IdT> ReadIds(core::BinaryReader* r) {
  std::vector<IdT> ids(r->Size(sizeof(typename IdT::value_type)));
  for (IdT& id : ids) id = ReadId<IdT>(r);
  return ids;
}

}  // namespace hdpv::mapping
