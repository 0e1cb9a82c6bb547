// Run the viewer's script against a stub DOM and canvas: it must draw without errors.
const fs = require("fs");
const page = fs.readFileSync(process.argv[2], "utf8");
const data = page.match(/<script id="meshes" type="application\/json">([\s\S]*?)<\/script>/)[1];
const code = page.match(/<script>([\s\S]*?)<\/script>/)[1];
let polygons = 0;
const ctx = { fillRect() {}, beginPath() {}, moveTo() {}, lineTo() {}, closePath() {},
  fill() { polygons++; }, stroke() {} };
const element = () => ({ append() {}, set onchange(f) {}, checked: true, type: "" });
global.document = {
  getElementById: id => id === "meshes" ? { textContent: data }
    : id === "view" ? { getContext: () => ctx, clientWidth: 800, clientHeight: 600 } : element(),
  createElement: element,
};
global.window = {};
new Function(code)();
console.log(polygons);
