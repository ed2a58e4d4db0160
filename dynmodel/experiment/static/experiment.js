/* A rating study written by `dynmodel experiment` (jsPsych 8).
 *
 * Everything the study needs is in config.js (window.DYNMODEL_EXPERIMENT, written by dynmodel
 * from the stimulus set): the question and scale of the plan, every stimulus with its speaker,
 * manipulation and level, and the set's counterbalanced presentation orders. This file is the
 * same for every study. The participant's ratings are saved as a CSV in dynmodel's ratings
 * schema (participant, speaker, manipulation, level, rating, ...), read by `dynmodel ratings`.
 *
 * URL parameters:  ?participant=3   which participant (an integer picks order ((3 - 1) mod n) + 1;
 *                                    any other text, e.g. Prolific's PROLIFIC_PID, is kept as the id
 *                                    and an order is drawn at random, recorded in the CSV's "order")
 *                  &order=2         force a presentation order (1-based)
 */
(function () {
  "use strict";
  var cfg = window.DYNMODEL_EXPERIMENT;
  var params = new URLSearchParams(window.location.search);
  // ?participant=N, or the id a recruitment site passes (Prolific: PROLIFIC_PID)
  var state = { participant: params.get("participant") || params.get("PROLIFIC_PID") || "", order: null,
    started: new Date().toISOString() };

  function escapeHtml(text) {
    return String(text).replace(/[&<>"']/g, function (c) {
      return { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c];
    });
  }

  function chooseOrder() {
    var n = cfg.orders.length;
    var forced = parseInt(params.get("order"), 10);
    if (forced >= 1 && forced <= n) return forced;
    var number = /^\s*\d+\s*$/.test(state.participant) ? parseInt(state.participant, 10) : NaN;
    if (number >= 1) return ((number - 1) % n) + 1;
    return 1 + Math.floor(Math.random() * n);
  }

  function participantLabel() {
    var p = state.participant.trim();
    return /^\d+$/.test(p) ? "p" + ("0" + parseInt(p, 10)).slice(-2) : p;
  }

  var scaleChoices = cfg.scale.values.map(String);

  function scalePrompt() {
    return '<p class="dm-question">' + escapeHtml(cfg.question) + "</p>" +
      '<p class="dm-anchors"><span>' + escapeHtml(cfg.scale.values[0]) + " = " + escapeHtml(cfg.scale.low) +
      "</span><span>" + escapeHtml(cfg.scale.values[cfg.scale.values.length - 1]) + " = " +
      escapeHtml(cfg.scale.high) + "</span></p>";
  }

  var jsPsych = initJsPsych({
    display_element: "dm-experiment",
    on_finish: function () { finish(); },
  });

  var timeline = [];

  timeline.push({
    type: jsPsychHtmlButtonResponse,
    stimulus: '<div class="dm-page" id="dm-consent"><h1>' + escapeHtml(cfg.title) + "</h1>" + cfg.consent_html + "</div>",
    choices: ["I agree to take part"],
    data: { dynmodel_kind: "consent" },
  });

  if (!state.participant) {
    timeline.push({
      type: jsPsychHtmlButtonResponse,
      stimulus: '<div class="dm-page" id="dm-participant"><p>Your participant number (the experimenter gives it to you):</p>' +
        '<p><input id="dm-participant-input" type="text" inputmode="numeric" autocomplete="off" size="12"></p></div>',
      choices: ["Continue"],
      enable_button_after: 0,
      on_load: function () {
        var input = document.getElementById("dm-participant-input");
        var button = document.querySelector("#jspsych-html-button-response-btngroup button");
        button.disabled = true;
        input.focus();
        input.addEventListener("input", function () {
          state.participant = input.value.trim();
          button.disabled = state.participant.length === 0;
        });
      },
      data: { dynmodel_kind: "participant" },
    });
  }

  timeline.push({
    type: jsPsychHtmlButtonResponse,
    stimulus: function () {
      return '<div class="dm-page" id="dm-instructions">' + cfg.instructions_html +
        "<p>You will see " + cfg.n_trials + " short videos. After each one, answer:</p>" + scalePrompt() + "</div>";
    },
    choices: ["Start"],
    data: { dynmodel_kind: "instructions" },
  });

  // the trials are made once the participant (and so the order) is known
  var trials = [];
  timeline.push({
    timeline: trials,
    on_timeline_start: function () {
      state.order = chooseOrder();
      buildTrials(state.order).forEach(function (t) { trials.push(t); });
    },
  });

  function attentionCheck(k) {
    var target = cfg.scale.values[Math.floor(Math.random() * cfg.scale.values.length)];
    return {
      type: jsPsychHtmlButtonResponse,
      stimulus: '<div class="dm-page dm-attention" data-target="' + target + '"><p>Attention check ' + k +
        ": to show that you are reading, please press <b>" + target + "</b>.</p></div>",
      choices: scaleChoices,
      data: { dynmodel_kind: "attention", target: target },
      on_finish: function (data) {
        data.answer = cfg.scale.values[data.response];
        data.passed = String(data.answer) === String(target);
      },
    };
  }

  function buildTrials(order) {
    var ids = cfg.orders[order - 1];
    var checks = [];
    for (var k = 1; k <= cfg.attention_checks; k++) checks.push(Math.round((k * ids.length) / (cfg.attention_checks + 1)));
    var trials = [];
    ids.forEach(function (id, index) {
      checks.forEach(function (position, k) { if (position === index && index > 0) trials.push(attentionCheck(k + 1)); });
      var s = cfg.stimuli[id];
      trials.push({
        type: jsPsychVideoButtonResponse,
        stimulus: [s.video_file],
        choices: scaleChoices,
        prompt: scalePrompt(),
        width: cfg.video_width || null,
        response_allowed_while_playing: cfg.response_allowed_while_playing,
        data: { dynmodel_kind: "rating", trial: index + 1, stimulus_id: id },
        on_finish: function (data) { data.rating = cfg.scale.values[data.response]; },
      });
    });
    return trials;
  }

  var endPage = {
    type: jsPsychHtmlButtonResponse,
    stimulus: '<div class="dm-page" id="dm-end"><h1>Thank you</h1>' + cfg.debrief_html +
      "<p>Your answers are saved as a file (ratings CSV) in your downloads.</p></div>",
    choices: ["Finish"],
    on_load: function () { save(); },
    data: { dynmodel_kind: "end" },
  };
  timeline.push(endPage);

  var COLUMNS = ["participant", "order", "trial", "stimulus_id", "speaker", "source_sequence", "manipulation",
    "level", "rating", "rt_ms", "question", "attention_checks_passed", "attention_checks", "started_utc",
    "experiment", "dynmodel_version"];

  function csvCell(value) {
    var text = value === null || value === undefined ? "" : String(value);
    return /[",\n\r]/.test(text) ? '"' + text.replace(/"/g, '""') + '"' : text;
  }

  function ratingsCsv() {
    var checks = jsPsych.data.get().filter({ dynmodel_kind: "attention" }).values();
    var passed = checks.filter(function (c) { return c.passed; }).length;
    var lines = [COLUMNS.join(",")];
    jsPsych.data.get().filter({ dynmodel_kind: "rating" }).values().forEach(function (d) {
      var s = cfg.stimuli[d.stimulus_id];
      var row = {
        participant: participantLabel(), order: state.order, trial: d.trial, stimulus_id: d.stimulus_id,
        speaker: s.speaker, source_sequence: s.source_sequence, manipulation: s.manipulation, level: s.level,
        rating: d.rating, rt_ms: Math.round(d.rt), question: cfg.question, attention_checks_passed: passed,
        attention_checks: checks.length, started_utc: state.started, experiment: cfg.title,
        dynmodel_version: cfg.dynmodel_version,
      };
      lines.push(COLUMNS.map(function (c) { return csvCell(row[c]); }).join(","));
    });
    return lines.join("\n") + "\n";
  }

  var saved = false;
  function save() {
    if (saved) return;
    saved = true;
    var csv = ratingsCsv();
    window.DYNMODEL_RATINGS_CSV = csv;  // for hosts that collect it (and for tests)
    if (typeof window.jatos !== "undefined") {  // JATOS: the server keeps the result
      window.jatos.submitResultData(csv);
      return;
    }
    var name = "ratings_" + participantLabel().replace(/[^A-Za-z0-9_-]/g, "_") + "_" +
      state.started.replace(/[:.]/g, "-") + ".csv";
    var link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([csv], { type: "text/csv" }));
    link.download = name;
    link.id = "dm-download";
    link.textContent = "Download the ratings again (" + name + ")";
    var page = document.getElementById("dm-end");
    if (page) page.appendChild(link);
    link.click();
  }

  function finish() {
    save();
    if (typeof window.jatos !== "undefined") window.jatos.endStudy();
    document.getElementById("dm-experiment").innerHTML =
      '<div class="dm-page" id="dm-done"><p>The study is over. You can close this window.</p></div>';
  }

  jsPsych.run(timeline);
})();
