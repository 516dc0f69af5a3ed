// sequence.rhai — plays recorded orders: the rudder order is the recorded channel "rudder" (deg,
// + starboard; a CSV column `rudder` or `rudder_deg`), interpolated at each control step, and the
// rpm order the channel "rpm" when the recording has one. Give the recording with
// `--input FILE.csv` (first column the time, t_s). The run stops at the recording's last time.
// This replays a trial or a model test's measured rudder as the order: the steering gear then
// lags it by its own dynamics; a recording of the measured (actual) rudder is therefore played a
// little late unless `lead` shifts it earlier.
//
// Parameters (--param K=V):
//   rpm   play the rpm channel when there is one, default true
//   lead  time by which the recording is played early [s], default 0

const play_rpm = param("rpm", true) && has_input("rpm");
const lead = param("lead", 0.0);
if !has_input("rudder") { throw "the recording has no rudder channel (a CSV column `rudder` or `rudder_deg`)"; }
let end_t = input_end();

fn step(s) {
    if s.t >= end_t { stop("end of the recorded inputs"); }
    if play_rpm {
        #{ rudder: input_at("rudder", s.t + lead), rpm: input_at("rpm", s.t + lead) }
    } else {
        input_at("rudder", s.t + lead)
    }
}
