/* A third-party subscriber to a TbT bus, in plain C with Cyclone DDS: the skin map once (which
 * sensor each pressure is), then joint states and tactile frames, printed with their names.
 *
 *   idlc -I idl idl/*.idl          # the C types, from TbT's IDL (CMake: idlc_generate)
 *   cc joint_listener.c *.c -lddsc -o joint_listener
 *   CYCLONEDDS_URI=file://$PWD/deploy/dds/cyclonedds.xml ./joint_listener --domain 0
 *
 * Exit 0 once it has printed --samples joint states and tactile frames (default 3) and the skin
 * map; 1 if they did not all come within --timeout seconds (default 20); 2 on a bad argument. */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sensor_msgs.h"
#include "tbt_msgs.h"

static long number(const char* text, long lo, long hi) {
  char* end = NULL;
  long v = strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < lo || v > hi) return lo - 1;
  return v;
}

int main(int argc, char** argv) {
  long domain = 0, samples = 3, timeout_s = 20;
  for (int i = 1; i + 1 < argc; i += 2) {
    long* out = strcmp(argv[i], "--domain") == 0    ? &domain
                : strcmp(argv[i], "--samples") == 0 ? &samples
                : strcmp(argv[i], "--timeout") == 0 ? &timeout_s
                                                    : NULL;
    long lo = out == &domain ? 0 : 1;
    if (out == NULL || (*out = number(argv[i + 1], lo, out == &domain ? 232 : 3600)) < lo) {
      fprintf(stderr, "usage: joint_listener [--domain N] [--samples N] [--timeout S]\n");
      return 2;
    }
  }
  dds_entity_t participant = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "joint_listener: no participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  /* TbT's QoS (deploy/dds/profiles.xml): the skin map is "state" (reliable, transient local: a
   * late joiner gets it), the sensor streams "sensor" (best effort, volatile). */
  dds_qos_t* state = dds_create_qos();
  dds_qset_reliability(state, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(state, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(state, DDS_HISTORY_KEEP_LAST, 1);
  dds_qos_t* sensor = dds_create_qos();
  dds_qset_reliability(sensor, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(sensor, DDS_HISTORY_KEEP_LAST, 8);
  dds_entity_t skin =
      dds_create_reader(participant,
                        dds_create_topic(participant, &tbt_msgs_msg_dds__SkinDescription__desc,
                                         "rt/tbt/skin_description", NULL, NULL),
                        state, NULL);
  dds_entity_t joints =
      dds_create_reader(participant,
                        dds_create_topic(participant, &sensor_msgs_msg_dds__JointState__desc,
                                         "rt/joint_states", NULL, NULL),
                        sensor, NULL);
  dds_entity_t tactile =
      dds_create_reader(participant,
                        dds_create_topic(participant, &tbt_msgs_msg_dds__TactileFrame__desc,
                                         "rt/tbt/tactile", NULL, NULL),
                        sensor, NULL);
  dds_delete_qos(state);
  dds_delete_qos(sensor);
  if (skin < 0 || joints < 0 || tactile < 0) {
    fprintf(stderr, "joint_listener: cannot create the readers\n");
    dds_delete(participant);
    return 1;
  }
  dds_entity_t waitset = dds_create_waitset(participant);
  dds_waitset_attach(waitset, dds_create_readcondition(skin, DDS_ANY_STATE), skin);
  dds_waitset_attach(waitset, dds_create_readcondition(joints, DDS_ANY_STATE), joints);
  dds_waitset_attach(waitset, dds_create_readcondition(tactile, DDS_ANY_STATE), tactile);

  char** names = NULL; /* the skin's sensor names, by pressure index */
  uint32_t sensors = 0;
  long joint_count = 0, tactile_count = 0;
  const dds_time_t deadline = dds_time() + DDS_SECS(timeout_s);
  while (!(names != NULL && joint_count >= samples && tactile_count >= samples)) {
    if (dds_waitset_wait_until(waitset, NULL, 0, deadline) <= 0) break; /* timed out */
    void* sample[1] = {NULL};
    dds_sample_info_t info;
    if (names == NULL && dds_take(skin, sample, &info, 1, 1) > 0) {
      const tbt_msgs_msg_dds__SkinDescription_* d = sample[0];
      if (info.valid_data) {
        sensors = d->patches._length;
        names = calloc(sensors, sizeof *names);
        for (uint32_t i = 0; i < sensors; ++i) names[i] = strdup(d->patches._buffer[i].name);
        printf("skin: robot %s, %u patches\n", d->robot, sensors);
      }
      dds_return_loan(skin, sample, 1);
    }
    sample[0] = NULL;
    if (joint_count < samples && dds_take(joints, sample, &info, 1, 1) > 0) {
      const sensor_msgs_msg_dds__JointState_* j = sample[0];
      if (info.valid_data && j->name._length > 0 && j->position._length == j->name._length) {
        printf("joint_states: %u joints, %s = %.4f rad\n", j->name._length, j->name._buffer[0],
               j->position._buffer[0]);
        ++joint_count;
      }
      dds_return_loan(joints, sample, 1);
    }
    sample[0] = NULL;
    if (names != NULL && tactile_count < samples && dds_take(tactile, sample, &info, 1, 1) > 0) {
      const tbt_msgs_msg_dds__TactileFrame_* t = sample[0];
      if (info.valid_data && t->pressure._length == sensors && sensors > 0) {
        uint32_t most = 0;
        for (uint32_t i = 1; i < sensors; ++i)
          if (t->pressure._buffer[i] > t->pressure._buffer[most]) most = i;
        printf("tactile: seq %llu, most pressed %s at %.3f\n", (unsigned long long)t->seq,
               names[most], t->pressure._buffer[most]);
        ++tactile_count;
      }
      dds_return_loan(tactile, sample, 1);
    }
  }
  const int ok = names != NULL && joint_count >= samples && tactile_count >= samples;
  if (!ok)
    fprintf(stderr, "joint_listener: within %ld s: skin map %s, %ld joint states, %ld frames\n",
            timeout_s, names ? "yes" : "no", joint_count, tactile_count);
  for (uint32_t i = 0; names != NULL && i < sensors; ++i) free(names[i]);
  free(names);
  dds_delete(participant);
  return ok ? 0 : 1;
}
