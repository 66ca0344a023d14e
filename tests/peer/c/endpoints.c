/* Lists the DDS endpoints a Cyclone DDS participant discovers on a domain, with their
 * USER_DATA, read from the DCPSPublication / DCPSSubscription built-in topics through
 * Cyclone's C API (Debian's cyclonedds-dev): one JSON object per line on stdout.
 * PyPI cyclonedds 11.0.1 crashes on take() from these readers, hence C.
 *
 *   endpoints <domain> <seconds>
 * Loopback-only configuration comes from CYCLONEDDS_URI as for the other peers. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "dds/dds.h"

static void json_string(const char *s) {
  putchar('"');
  for (; s && *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\') printf("\\%c", c);
    else if (c < 0x20 || c >= 0x7f) printf("\\u%04x", c);
    else putchar(c);
  }
  putchar('"');
}

static void drain(dds_entity_t reader, const char *kind) {
  void *samples[16] = {0};
  dds_sample_info_t infos[16];
  for (;;) {
    int n = dds_take(reader, samples, infos, 16, 16);
    if (n <= 0) break;
    for (int i = 0; i < n; i++) {
      if (!infos[i].valid_data) continue;
      dds_builtintopic_endpoint_t *e = samples[i];
      void *ud = NULL;
      size_t sz = 0;
      bool has = e->qos && dds_qget_userdata(e->qos, &ud, &sz);
      printf("{\"kind\":\"%s\",\"topic\":", kind);
      json_string(e->topic_name);
      printf(",\"type\":");
      json_string(e->type_name);
      printf(",\"user_data\":");
      if (has && ud) {
        char *text = malloc(sz + 1);
        if (text) {
          memcpy(text, ud, sz);
          text[sz] = 0;
          json_string(text);
          free(text);
        } else {
          printf("null");
        }
      } else {
        printf("null");
      }
      printf("}\n");
      dds_free(ud);
    }
    dds_return_loan(reader, samples, n);
  }
}

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: endpoints <domain> <seconds>\n");
    return 2;
  }
  dds_domainid_t domain = (dds_domainid_t)atoi(argv[1]);
  double seconds = atof(argv[2]);
  dds_entity_t pp = dds_create_participant(domain, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(-pp));
    return 1;
  }
  dds_entity_t pubs = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, NULL, NULL);
  dds_entity_t subs = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, NULL, NULL);
  if (pubs < 0 || subs < 0) {
    fprintf(stderr, "built-in readers: %s\n", dds_strretcode(-(pubs < 0 ? pubs : subs)));
    return 1;
  }
  struct timespec t0, t;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  do {
    drain(pubs, "writer");
    drain(subs, "reader");
    fflush(stdout);
    dds_sleepfor(DDS_MSECS(50));
    clock_gettime(CLOCK_MONOTONIC, &t);
  } while ((t.tv_sec - t0.tv_sec) + (t.tv_nsec - t0.tv_nsec) * 1e-9 < seconds);
  dds_delete(pp);
  return 0;
}
