// three.js for the modules the render worker shares with the page (view-world.js, view-content.js,
// board-model.js, primitives.js): a module worker has no import map, so they take three.js by its
// URL here (the same URL the page's import map gives 'three', so page and addons share one instance).

export * from '/vendor/three/build/three.module.js';
