// The work-group reduction of the OpenCL kernel sets that sum into partials (DNA-SLAM's scale and
// normalEquations, pfslam's estimate): each work-item sums its share of the elements, this file's
// groupSums adds the items' sums pairwise in local memory, and the group writes its totals; the
// host adds the groups' partials in group order (runtime.h PartialSums), so the result does not
// depend on how the device scheduled the groups. Sums are double where the device has it
// (REDUCE_IN_DOUBLE, as the CPU backends), else float.
#pragma OPENCL FP_CONTRACT OFF

#ifdef REDUCE_IN_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double Sum;
#else
typedef float Sum;
#endif

// Adds each item's `terms` sums (sums[k]) over the work-group (a power of two items) in scratch
// (terms x items values), and stores the group's totals in partials[group * terms + k].
static inline void groupSums(const Sum* sums, int terms, local Sum* scratch, global Sum* partials) {
  const uint item = get_local_id(0), items = get_local_size(0);
  for (int k = 0; k < terms; ++k) scratch[k * items + item] = sums[k];
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint span = items / 2; span > 0; span /= 2) {
    if (item < span)
      for (int k = 0; k < terms; ++k) scratch[k * items + item] += scratch[k * items + item + span];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  for (uint k = item; k < (uint)terms; k += items) partials[get_group_id(0) * terms + k] = scratch[k * items];
}
