#include <cstdio>
int main() { std::puts("rftdem"); return 0; }
