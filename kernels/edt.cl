/* WIP */
__kernel void wip(void) {}
