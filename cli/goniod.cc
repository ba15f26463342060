// Placeholder of the skeleton: goniod, the acquisition daemon (its owner fills it).
int main() { return 2; }
