// PLACEHOLDER (issue 3 in progress): replaced by its owner.
