// ESLint for the dashboard's own modules (web/js): the recommended rules, ES modules in the
// browser. The vendored uPlot is not ours and is left out. Run by tests/test_lint.py.
import js from "@eslint/js";
import globals from "globals";

export default [
  { ignores: ["web/vendor/**", "node_modules/**", ".venv/**", "test-artifacts/**"] },
  js.configs.recommended,
  {
    files: ["web/js/**/*.js"],
    languageOptions: { ecmaVersion: 2023, sourceType: "module", globals: { ...globals.browser } },
  },
];
