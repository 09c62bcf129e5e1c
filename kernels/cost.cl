/* WIP */
__kernel void wip2(void) {}
