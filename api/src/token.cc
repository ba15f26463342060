// Placeholder of the skeleton; its owner fills it.
