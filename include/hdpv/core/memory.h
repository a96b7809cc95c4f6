#pragma once
// Process-wide allocator settings.

namespace hdpv::core {

// Keeps freed heap memory for reuse instead of returning it to the OS.
// Why: every frame allocates and frees images and tables of 1-10 MB. glibc
// serves blocks that large with mmap and unmaps them on free, so each frame
// faults its pages in again; on the virtual machines we measured, a fresh
// 9 MB table cost 28 ms of page faults against 0.4 ms when reused (PanoDARS's
// Delaunay weights). Peak memory is unchanged: the heap holds at most what
// the process once used at the same time; blocks over 32 MiB still use mmap. Call once at the start of main();
// no-op where the C library has no such control.
void KeepFreedMemory();

}  // namespace hdpv::core
